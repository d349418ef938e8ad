"""A real browser drives JupyterLab: open 02_manual_control.ipynb, run all cells, press the teleop
panel's *forward* button and watch the pose readout move.

JupyterLab (from this venv) serves a scratch copy of the notebook on loopback, on a free port,
with a random token; Playwright drives Debian's chromium (``scripts/setup_browser.sh`` installs
it; Playwright never downloads a browser here). Screenshots go to ``artifacts/browser/``.
Skipped, with the reason, when /usr/bin/chromium is absent.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "notebooks" / "02_manual_control.ipynb"
ARTIFACTS = ROOT / "artifacts" / "browser"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's chromium at /usr/bin/chromium "
                                                     "(run scripts/setup_browser.sh)"),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url: str, timeout: float = 2.0):
    with urllib.request.urlopen(url, timeout=timeout) as r:  # noqa: S310 - loopback only
        return json.loads(r.read().decode())


@pytest.fixture()
def lab(tmp_path):
    """A JupyterLab server on a scratch copy of the project's notebook; yields (url, token, api)."""
    pytest.importorskip("jupyterlab", reason="pip install -e '.[lab]'")
    work = tmp_path / "project"
    (work / "notebooks").mkdir(parents=True)
    (work / "assignments").mkdir()
    shutil.copy(NOTEBOOK, work / "notebooks" / NOTEBOOK.name)
    port, token = _free_port(), secrets.token_hex(16)
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(tmp_path / "jconfig"),
               JUPYTERLAB_SETTINGS_DIR=str(tmp_path / "lab-settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "lab-workspaces"),
               JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"), PRACTICA_BACKEND="sim")
    news = tmp_path / "lab-settings" / "@jupyterlab" / "apputils-extension"
    news.mkdir(parents=True)
    (news / "notification.jupyterlab-settings").write_text('{"fetchNews": "false", "checkForUpdates": false}')
    log = open(tmp_path / "jupyterlab.log", "wb")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(
        [sys.executable, "-m", "jupyterlab", "--no-browser", f"--ServerApp.port={port}",
         "--ServerApp.ip=127.0.0.1", f"--IdentityProvider.token={token}",
         f"--ServerApp.root_dir={work}", "--ServerApp.port_retries=0",
         "--LabApp.expose_app_in_browser=True", "--LabApp.news_url=", "--LabApp.extension_manager=readonly",
         "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
         *(["--allow-root"] if os.geteuid() == 0 else [])],
        cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    api = f"http://127.0.0.1:{port}/api"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                _get(f"{api}/status?token={token}")
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    log.flush()
                    pytest.fail("JupyterLab did not start:\n" + (tmp_path / "jupyterlab.log").read_text()[-3000:])
                time.sleep(0.3)
        yield f"http://127.0.0.1:{port}", token, api
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)  # the server we started, and its kernels
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
        log.close()


def _kernels_idle(api: str, token: str) -> bool:
    """True when a kernel exists and all are idle. A failed request (jupyter_server answers
    500 for a moment while a kernel is being started on a loaded machine) counts as "not yet"."""
    try:
        kernels = _get(f"{api}/kernels?token={token}")
    except OSError:  # urllib's HTTPError and URLError are OSErrors
        return False
    return bool(kernels) and all(k.get("execution_state") == "idle" for k in kernels)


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
            while not _kernels_idle(api, token):
                assert time.monotonic() < deadline, "the kernel did not start"
                time.sleep(0.5)
            page.screenshot(path=str(ARTIFACTS / "01_opened.png"))
            page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
            forward = page.locator(".practica-forward")
            forward.wait_for(state="visible", timeout=150_000)
            time.sleep(1.0)
            deadline = time.monotonic() + 120
            while not _kernels_idle(api, token):  # let the last cells (the unattended check) finish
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
            page.locator(".practica-stop").click()
            assert moved is not None, f"the pose readout did not move forward: {before!r} -> {readout.inner_text()!r}"
            assert moved != before
        finally:
            context.close()
