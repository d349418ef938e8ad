"""A real browser drives JupyterLab: open 02_manual_control.ipynb, run all cells, press the teleop
panel's *forward* button and watch the pose readout move.

JupyterLab (from this venv) serves a scratch copy of the notebook on loopback, on a free port,
with a random token; Playwright drives Debian's chromium (``scripts/setup_browser.sh`` installs
it; Playwright never downloads a browser here). Screenshots go to ``artifacts/browser/``.
Skipped, with the reason, when /usr/bin/chromium is absent.
"""

from __future__ import annotations

import re
import shutil
import time

import pytest

from ._lab import ARTIFACTS, CHROMIUM, CHROMIUM_ARGS, NEEDS_CHROMIUM, REPO_ROOT, kernels_idle

NOTEBOOK = REPO_ROOT / "notebooks" / "02_manual_control.ipynb"

pytestmark = [
    pytest.mark.browser,
    NEEDS_CHROMIUM,
]


@pytest.fixture()
def lab(tmp_path, lab_server):
    """A JupyterLab server on a scratch copy of the project's notebook; (url, token, api)."""
    work = tmp_path / "project"
    (work / "notebooks").mkdir(parents=True)
    (work / "assignments").mkdir()
    shutil.copy(NOTEBOOK, work / "notebooks" / NOTEBOOK.name)
    # the drives above the panel unpaced: they are not what this test watches (the panel drives
    # in real time at any kernel speed)
    return lab_server(work, env_extra={"PRACTICA_SPEED": "max"})


def _x_of(text: str) -> float:
    m = re.search(r"x = (-?\d+(?:\.\d+)?) m", text)
    assert m, f"no x in the pose readout {text!r}"
    return float(m.group(1))


def test_run_all_then_forward_moves_the_robot(lab, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api", reason="pip install playwright (test extra)")
    url, token, api = lab
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with sync_api.sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            user_data_dir=str(tmp_path / "chromium-profile"), executable_path=str(CHROMIUM),
            headless=True, args=CHROMIUM_ARGS, viewport={"width": 1400, "height": 1000})
        try:
            page = context.pages[0] if context.pages else context.new_page()
            page.goto(f"{url}/lab/tree/notebooks/{NOTEBOOK.name}?token={token}", timeout=60_000)
            page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
            page.wait_for_function("window.jupyterapp && window.jupyterapp.commands", timeout=60_000)
            # the kernel must be up before running (a fresh session starts one)
            deadline = time.monotonic() + 60
            while not kernels_idle(api, token):
                assert time.monotonic() < deadline, "the kernel did not start"
                time.sleep(0.5)
            page.screenshot(path=str(ARTIFACTS / "01_opened.png"))
            page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
            forward = page.locator(".practica-forward")
            forward.wait_for(state="visible", timeout=150_000)
            time.sleep(1.0)
            deadline = time.monotonic() + 120
            while not kernels_idle(api, token):  # let the last cells (the unattended check) finish
                assert time.monotonic() < deadline, "the notebook did not finish running"
                time.sleep(0.5)
            body = page.locator(".jp-Notebook").inner_text()
            page.screenshot(path=str(ARTIFACTS / "02_ran_all.png"), full_page=True)
            assert "Traceback" not in body and "AssertionError" not in body, body[-3000:]

            readout = page.locator(".practica-pose")
            forward.scroll_into_view_if_needed()
            before = readout.inner_text()
            x0 = _x_of(before)
            page.screenshot(path=str(ARTIFACTS / "03_before_forward.png"))
            forward.click()
            moved = None
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline:
                text = readout.inner_text()
                if "x =" in text and _x_of(text) > x0 + 0.3:
                    moved = text
                    break
                time.sleep(0.25)
            readout.scroll_into_view_if_needed()
            page.screenshot(path=str(ARTIFACTS / "04_after_forward.png"))
            status = page.locator(".practica-status")
            sending = status.inner_text()
            page.locator(".practica-stop").click()
            assert moved is not None, f"the pose readout did not move forward: {before!r} -> {readout.inner_text()!r}"
            assert moved != before
            assert "(buttons)" in sending and "linear.x = +1.00" in sending, sending

            # arrow keys: click the panel (keyboard focus), hold up: the status names the command
            page.locator(".practica-teleop .practica-pose").click()
            page.keyboard.down("ArrowUp")
            try:
                page.wait_for_function(
                    "() => document.querySelector('.practica-status').innerText.includes('(keys)')",
                    timeout=10_000)
                held = status.inner_text()
            finally:
                page.keyboard.up("ArrowUp")
            page.screenshot(path=str(ARTIFACTS / "05_keys_held.png"))
            assert "linear.x = +1.00" in held, held
        finally:
            context.close()
