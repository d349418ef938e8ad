"""A student's round trip in a real browser, for every notebook: open it in JupyterLab, run all,
save, shut the kernel down, reopen it, and find every picture still there.

Each notebook runs in a scratch copy of the project of its own (the notebook copied; assignments,
instructor, pyproject.toml and tests/data linked), all served by one JupyterLab for the module
(``shared_lab`` in tests/browser/conftest.py), each
opened in a workspace of its own so no tab of another test comes back. The kernel is started by
JupyterLab without pytest's environment, so it is a *watched* kernel: live views animate, widgets
are shown; runs are unpaced (``PRACTICA_SPEED=max``): what this test proves is that every picture
survives the round trip, which no pace changes (tests/browser/test_jupyterlab_during_runs.py
clicks during paced runs). Every wait is for a condition (the cells' execution counts, the saved
file), not a fixed time. ``PRACTICA_USE_REFERENCE=1`` runs notebook 03-05 with the instructor's
solution, as a student who finished the assignment sees them. After the reopen the widget models are gone (a new kernel), which is
exactly when a picture kept only in a widget would vanish.

Screenshots go to ``artifacts/browser/notebooks/``: ``NN_live_*.png`` (widget cells while the
kernel runs) and ``NN_reopened_cCC.png`` (every cell with a picture, after the reopen).
"""

from __future__ import annotations

import json
import re
import shutil
import time
from pathlib import Path

import pytest

from ._lab import (
    ARTIFACTS,
    NEEDS_CHROMIUM,
    REPO_ROOT,
    shutdown_kernels,
    wait_idle,
)

NOTEBOOKS = sorted(p.name for p in (REPO_ROOT / "notebooks").glob("*.ipynb"))
SHOTS = ARTIFACTS / "notebooks"
#: how long "run all" may take per notebook (s of wall time on a loaded 2-core machine)
RUN_TIMEOUT_S = 900
#: cells that show a view (LiveView/Teleop/ForceView ``.show()``, a GoalPicker as the cell's value):
#: the rule of tests/test_notebook_pictures.py
VIEW_CELL = re.compile(r"\b(view|teleop|live_view)\.show\(|^picker\s*$", re.M)

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.timeout(1800),
    NEEDS_CHROMIUM,
]


#: every cell in the DOM, so each can be screenshot and counted
SETTINGS = {"@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"}}
#: the kernels: unpaced, and notebooks 03-05 on the reference
KERNEL_ENV = {"PRACTICA_SPEED": "max", "PRACTICA_USE_REFERENCE": "1"}


def _project(tmp_path: Path, name: str) -> Path:
    work = tmp_path / "project"
    (work / "notebooks").mkdir(parents=True)
    shutil.copy(REPO_ROOT / "notebooks" / name, work / "notebooks" / name)
    for linked in ("assignments", "instructor", "practica_instructor", "pyproject.toml"):  # how notebooks find the root (and the reference)
        if (REPO_ROOT / linked).exists():
            (work / linked).symlink_to(REPO_ROOT / linked)
    (work / "tests").mkdir()
    (work / "tests" / "data").symlink_to(REPO_ROOT / "tests" / "data")
    return work


def _picture_cells(nb: dict) -> list[int]:
    """Indexes of the code cells whose saved outputs hold a plain image/png."""
    return [i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code" and any(
        "image/png" in o.get("data", {}) for o in c.get("outputs", []))]


#: how far "run all" got: code cells with an execution count, code cells, an error shown
RUN_STATE = """() => {
    const nb = window.jupyterapp.shell.currentWidget.content;
    const code = nb.widgets.filter(c => c.model.type === 'code');
    return [code.filter(c => c.model.executionCount !== null).length, code.length,
            nb.node.innerText.includes('Traceback')];
}"""


def _wait_ran_all(page, api: str, token: str) -> None:
    """Until every code cell has run (or one failed, so run-all stopped) and the kernel is idle."""
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while True:
        ran, total, failed = page.evaluate(RUN_STATE)
        if ran == total or failed:
            break
        assert time.monotonic() < deadline, f"run all: {ran} of {total} cells ran in {RUN_TIMEOUT_S} s"
        time.sleep(0.25)
    wait_idle(api, token, RUN_TIMEOUT_S)


def _save(page, path: Path) -> dict:
    """Save the notebook and wait until the server has written it (a new file, whole). Not "until
    the page is clean": a live view may still touch its output after the run, which marks the page
    changed again although the file holds every picture."""
    before = path.stat().st_mtime_ns
    page.evaluate("window.jupyterapp.commands.execute('docmanager:save')")
    deadline = time.monotonic() + 60
    while True:
        try:
            if path.stat().st_mtime_ns != before:
                saved = json.loads(path.read_text(encoding="utf-8"))
                if _picture_cells(saved):
                    return saved
        except json.JSONDecodeError:  # caught mid-write
            pass
        assert time.monotonic() < deadline, f"{path.name}: saved without a picture"
        time.sleep(0.25)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_round_trip_keeps_every_picture(name, tmp_path, shared_lab):
    lab = shared_lab(SETTINGS, KERNEL_ENV)
    url, token, api = lab.url, lab.token, lab.api
    work = _project(tmp_path, name)
    SHOTS.mkdir(parents=True, exist_ok=True)
    prefix = name[:2]
    for old in SHOTS.glob(f"{prefix}_*.png"):
        old.unlink()
    page = lab.context.new_page()
    page.set_viewport_size({"width": 1400, "height": 2200})
    path, workspace = lab.path_of(work, name)
    notebook_url = f"{url}/lab/workspaces/{workspace}/tree/{path}?token={token}"

    def open_notebook() -> None:
        page.goto(notebook_url, timeout=90_000)
        page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=90_000)
        page.wait_for_function("window.jupyterapp && window.jupyterapp.commands", timeout=60_000)
        wait_idle(api, token, 120)

    open_notebook()
    page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
    _wait_ran_all(page, api, token)
    page.wait_for_timeout(1000)  # the live views' last frames reach the page
    body = page.locator(".jp-Notebook").inner_text()
    at = body.find("Traceback")
    assert at < 0, body[max(0, at - 1500): at + 2500]
    for k, out in enumerate(page.locator(".jp-Cell-outputWrapper:has(.jupyter-widgets)").all()):
        out.scroll_into_view_if_needed()
        out.screenshot(path=str(SHOTS / f"{prefix}_live_{k}.png"))
    saved = _save(page, work / "notebooks" / name)
    shutdown_kernels(api, token)

    expected = _picture_cells(saved)
    views = [i for i, c in enumerate(saved["cells"]) if c["cell_type"] == "code"
             and VIEW_CELL.search("".join(c["source"]))]
    assert set(views) <= set(expected), f"{name}: view cells {views} saved without a picture"
    open_notebook()  # a fresh page load and a new kernel: no widget model survives
    cells = page.locator(".jp-Notebook .jp-Cell")
    shown = []
    for i in expected:
        cell = cells.nth(i)
        cell.scroll_into_view_if_needed()
        imgs = cell.locator(".jp-OutputArea-output img")
        if imgs.count():
            shown.append(i)
            out = cell.locator(".jp-Cell-outputWrapper")
            out.scroll_into_view_if_needed()
            out.screenshot(path=str(SHOTS / f"{prefix}_reopened_c{i:02d}.png"))
    page.wait_for_timeout(1000)  # a widget that cannot render says so asynchronously
    body = page.locator(".jp-Notebook").inner_text()
    assert "Error displaying widget" not in body, "a widget left an error after reopening"
    assert expected, f"{name}: no pictures saved"
    assert shown == expected, f"{name}: pictures missing after reopen in cells {set(expected) - set(shown)}"
