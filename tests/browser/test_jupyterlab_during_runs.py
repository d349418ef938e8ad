"""A student in a real browser, while things run: clicks during a drive act at once (speed and
stop in 02's drive, speed in 03's force-view drive, a goal sent while a cell waits for the robot
in 03, seen by the node within a frame of simulated time), a broken file gives one short error,
a restart mid-drive leaves the last frame marked (02 and 03), the goal picker refuses a goal
outside the map, and the teleop panel beside its live view (and 03's picker beside the view it
steers) fit a 1366 x 768 screen, keys driving without scrolling.

JupyterLab (this venv) serves a scratch copy of the project; Playwright drives Debian's chromium.
Every test takes screenshots into ``artifacts/browser/during_runs/`` and checks them (a real
picture; the named elements visible and not overlapping: ``_inspect.shot``). Cells are run one by
one, found by a line of their source, as a student runs them.
"""

from __future__ import annotations

import re
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from ..conftest import REFERENCE_SOURCE
from ..conftest import REPO_ROOT as ROOT
from ._inspect import shot
from ._lab import CHROMIUM, CHROMIUM_ARGS, NEEDS_CHROMIUM, kernels_idle, wait_idle

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.timeout(900),
    NEEDS_CHROMIUM,
]

#: a plain picture output (a live view's image, what the saved notebook keeps)
PICTURE = ".jp-OutputArea-output[data-mime-type='image/png'] img"
#: a live view: its frames in a widget while the run plays (the plain picture after it, hidden
#: meanwhile, is what the saved notebook keeps and what shows once a run on its own has ended)
LIVE_VIEW = f"img.practica-live-image, {PICTURE}"
LAB_DRIVE = "class ScriptedDriver:"           # 02: the lab's drive (blocking, paced at 1x)
TELEOP = "teleop = Teleop(ctx"               # 02: the teleop panel


def _project(tmp_path: Path, name: str, *, broken_student_file: str | None = None) -> Path:
    work = tmp_path / "project"
    (work / "notebooks").mkdir(parents=True)
    shutil.copy(ROOT / "notebooks" / name, work / "notebooks" / name)
    for linked in ("instructor", "practica_instructor", "pyproject.toml"):
        if (ROOT / linked).exists():
            (work / linked).symlink_to(ROOT / linked)
    if broken_student_file is None:
        (work / "assignments").symlink_to(ROOT / "assignments")
    else:  # a private copy of assignment 3, its file the student's own
        shutil.copytree(ROOT / "assignments", work / "assignments", symlinks=True)
        (work / "assignments" / "assignment3" / "potential_fields_nav.py").write_text(broken_student_file)
    (work / "tests").mkdir()
    (work / "tests" / "data").symlink_to(ROOT / "tests" / "data")
    return work


class Lab:
    """One notebook open in JupyterLab."""

    def __init__(self, page, url: str, token: str, api: str, name: str):
        self.page, self.api, self.token = page, api, token
        page.goto(f"{url}/lab/tree/notebooks/{name}?token={token}", timeout=90_000)
        page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=90_000)
        page.wait_for_function("window.jupyterapp && window.jupyterapp.commands", timeout=60_000)
        wait_idle(api, token, 120)

    def cell_index(self, text: str) -> int:
        i = self.page.evaluate("""(text) => {
            const nb = window.jupyterapp.shell.currentWidget.content;
            return nb.widgets.findIndex(c => c.model.sharedModel.getSource().includes(text));
        }""", text)
        assert i >= 0, f"no cell contains {text!r}"
        return i

    def cell(self, text: str):
        return self.page.locator(".jp-Notebook .jp-Cell").nth(self.cell_index(text))

    def run(self, text: str, *, wait: bool = True, timeout: float = 300) -> None:
        """Select the cell containing ``text`` and run it (Shift+Enter without moving on)."""
        self.page.evaluate("""(i) => {
            const nb = window.jupyterapp.shell.currentWidget.content;
            nb.activeCellIndex = i; nb.deselectAll();
            window.jupyterapp.commands.execute('notebook:run-cell');  // not awaited: the run goes on
            return null;
        }""", self.cell_index(text))
        if wait:
            self.page.wait_for_timeout(500)
            wait_idle(self.api, self.token, timeout)

    def run_up_to(self, text: str, timeout: float = 300) -> None:
        """Run every cell above the one containing ``text`` (Run > Run All Above Selected Cell)."""
        self.page.evaluate("""(i) => {
            const nb = window.jupyterapp.shell.currentWidget.content;
            nb.activeCellIndex = i; nb.deselectAll();
            return window.jupyterapp.commands.execute('notebook:run-all-above');
        }""", self.cell_index(text))
        self.page.wait_for_timeout(1000)
        wait_idle(self.api, self.token, timeout)

    def busy(self) -> bool:
        return not kernels_idle(self.api, self.token)

    def add_cell_below(self, text: str, source: str) -> None:
        """Insert a code cell holding ``source`` below the cell containing ``text`` (as a student
        adds a cell of their own)."""
        self.page.evaluate("""async ([i, source]) => {
            const nb = window.jupyterapp.shell.currentWidget.content;
            nb.activeCellIndex = i; nb.deselectAll();
            await window.jupyterapp.commands.execute('notebook:insert-cell-below');
            nb.activeCell.model.sharedModel.setSource(source);
            return null;
        }""", [self.cell_index(text), source])

    def running(self, text: str) -> bool:
        """The cell containing ``text`` is running or queued (its prompt reads ``[*]``)."""
        return "*" in self.cell(text).locator(".jp-InputPrompt").inner_text()

    def wait_done(self, text: str, timeout: float) -> None:
        """Until the cell containing ``text`` has run (its prompt shows an execution count)."""
        deadline = time.monotonic() + timeout
        while self.running(text):
            assert time.monotonic() < deadline, f"the cell did not end within {timeout:.0f} s"
            time.sleep(0.5)

    def text_of(self, text: str) -> str:
        return self.cell(text).locator(".jp-Cell-outputWrapper").inner_text()


def open_lab(lab_server, browser, project: Path, name: str, *, height: int = 900,
             env_extra: dict[str, str] | None = None) -> tuple[Any, Lab]:
    """Serve ``project`` with JupyterLab and open its notebook ``name`` on a 1366 x ``height`` page."""
    url, token, api = lab_server(project, settings=SETTINGS, **({"env_extra": env_extra} if env_extra else {}))
    page = browser.new_page(viewport={"width": 1366, "height": height})
    return page, Lab(page, url, token, api, name)


@pytest.fixture()
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="pip install playwright (test extra)")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


SETTINGS: dict = {}


def _wait_text(locator, pattern: str, timeout_s: float = 120.0) -> str:
    deadline = time.monotonic() + timeout_s
    text = ""
    while time.monotonic() < deadline:
        text = locator.inner_text() if locator.count() else ""
        if re.search(pattern, text):
            return text
        time.sleep(0.25)
    raise AssertionError(f"{pattern!r} did not appear: {text[-600:]!r}")


def test_02_speed_and_stop_clicked_during_the_drive_act_at_once(tmp_path, lab_server, browser):
    page, lab = open_lab(lab_server, browser, _project(tmp_path, "02_manual_control.ipynb"), "02_manual_control.ipynb")
    lab.run_up_to(LAB_DRIVE)
    drive = lab.cell(LAB_DRIVE)

    # speed: 5x while the drive plays at 1x (23 s of drive)
    lab.run(LAB_DRIVE, wait=False)
    five = drive.locator(".practica-run-controls button", has_text="5x")
    five.wait_for(state="visible", timeout=60_000)
    five.scroll_into_view_if_needed()
    page.wait_for_timeout(2000)

    assert lab.busy(), "the drive should still be running: " + lab.text_of(LAB_DRIVE)[-1500:]
    five.click()
    # the live view's first frame may take a moment on a loaded machine: wait for it, then look
    drive.locator(LIVE_VIEW).first.wait_for(state="visible",
                                                                                           timeout=60_000)
    shot(page, "02_speed_clicked_mid_drive", {"speed buttons": f".jp-Cell >> nth={lab.cell_index(LAB_DRIVE)} >> .practica-speed",
                                               "live view": f".jp-Cell >> nth={lab.cell_index(LAB_DRIVE)} >> {LIVE_VIEW}"})
    ended = _wait_text(drive.locator(".practica-run-ended"), r"the run has ended", 120)
    assert "played at 5x" in ended, f"the 5x click should have re-paced the running drive: {ended!r}"
    wait_idle(lab.api, lab.token, 120)
    assert "plan finished: True" in lab.text_of(LAB_DRIVE)

    # stop: the same drive again, stopped 2 s in
    lab.run(LAB_DRIVE, wait=False)
    stop = drive.locator(".practica-stop-run")
    stop.wait_for(state="visible", timeout=60_000)
    page.wait_for_timeout(2000)
    assert lab.busy()
    stop.click()
    ended = _wait_text(drive.locator(".practica-run-ended"), r"stopped at t = [\d.]+ s", 60)
    wait_idle(lab.api, lab.token, 60)
    out = lab.text_of(LAB_DRIVE)
    assert "(stopped with the stop button)" in out and "plan finished: False" in out, out[-500:]
    t_stop = float(re.search(r"stopped at t = ([\d.]+) s", ended).group(1))
    assert 0 < t_stop < 15, f"stopped early in the 23 s drive: {ended!r}"
    drive.scroll_into_view_if_needed()
    drive.locator(LIVE_VIEW).first.wait_for(state="visible",
                                                                                           timeout=60_000)
    shot(page, "02_stopped_mid_drive", {"note": ".practica-run-ended",
                                        "live view": f".jp-Cell >> nth={lab.cell_index(LAB_DRIVE)} >> {LIVE_VIEW}"})


def _restart_mid_run_and_see_the_mark(page, lab: Lab, run_cell: str, shot_name: str, run_s: float) -> None:
    """Run ``run_cell`` (a paced drive of ``run_s`` s), restart the kernel 3 s in, and see the last
    frame marked and the run's buttons say they no longer reach a kernel. JupyterLab takes no more
    updates from the old kernel once a restart begins, so the marks that kernel sends on its way
    out (tests/test_viz_kernel_controls.py) are dropped here: the page shows the mark itself, from
    the t the run last told it (practica.viz.display.WIDGET_CSS)."""
    drive = lab.cell(run_cell)
    lab.run(run_cell, wait=False)
    drive.locator(".practica-stop-run").wait_for(state="visible", timeout=60_000)
    drive.locator("img.practica-live-image").wait_for(state="visible", timeout=60_000)
    page.wait_for_timeout(3000)
    assert lab.busy()
    mark = drive.locator(".practica-restart-note .practica-when-gone")
    assert not mark.is_visible(), "the restart mark shows only once the kernel is restarted"
    page.evaluate("() => { window.jupyterapp.commands.execute('kernelmenu:restart'); return null; }")
    page.locator(".jp-Dialog .jp-mod-accept").click(timeout=20_000)
    mark.wait_for(state="visible", timeout=60_000)
    note = mark.inner_text()
    assert re.search(r"interrupted at t = [\d.]+ s", note) and "the kernel was restarted" in note, note
    assert 0 < float(re.search(r"t = ([\d.]+) s", note).group(1)) < run_s, note
    buttons = drive.locator(".practica-run-controls .practica-when-gone")
    buttons.wait_for(state="visible", timeout=10_000)
    assert "no longer reach it" in buttons.inner_text()
    page.wait_for_timeout(1500)
    wait_idle(lab.api, lab.token, 120)
    i = lab.cell_index(run_cell)
    drive.locator("img.practica-live-image").scroll_into_view_if_needed()
    _, found = shot(page, shot_name, {
        "mark": f".jp-Cell >> nth={i} >> .practica-restart-note .practica-when-gone",
        "last frame": f".jp-Cell >> nth={i} >> img.practica-live-image"}, apart=False)
    m, f = found["mark"], found["last frame"]
    assert f["x"] <= m["x"] and m["x"] + m["width"] <= f["x"] + f["width"] + 1 \
        and f["y"] <= m["y"] and m["y"] + m["height"] <= f["y"] + f["height"] + 1, \
        f"the mark should sit on the last frame: {m} {f}"


def test_02_restart_mid_drive_marks_the_last_frame(tmp_path, lab_server, browser):
    page, lab = open_lab(lab_server, browser, _project(tmp_path, "02_manual_control.ipynb"), "02_manual_control.ipynb")
    lab.run_up_to(LAB_DRIVE)
    _restart_mid_run_and_see_the_mark(page, lab, LAB_DRIVE, "02_restarted_mid_drive", 23.0)


def test_03_restart_mid_drive_marks_the_last_frame(tmp_path, lab_server, browser):
    page, lab = open_lab(lab_server, browser, _project(tmp_path, "03_potential_fields.ipynb"), "03_potential_fields.ipynb", env_extra={"PRACTICA_USE_REFERENCE": "1"})
    lab.run(SETUP_03)
    lab.run(PICKER)
    _restart_mid_run_and_see_the_mark(page, lab, RUN_03, "03_restarted_mid_drive", 40.0)


def test_02_teleop_beside_its_view_fits_1366x768_and_keys_do_not_scroll(tmp_path, lab_server, browser):
    page, lab = open_lab(lab_server, browser, _project(tmp_path, "02_manual_control.ipynb"), "02_manual_control.ipynb", height=768)
    lab.run_up_to(LAB_DRIVE)
    lab.run(TELEOP)
    cell = lab.cell(TELEOP)
    panel = cell.locator(".practica-teleop")
    panel.wait_for(state="visible", timeout=60_000)
    page.wait_for_timeout(1000)
    # the student scrolls so the cell's outputs are on screen
    cell.locator(".jp-Cell-outputWrapper").evaluate("e => e.scrollIntoView({block: 'start'})")
    page.wait_for_timeout(500)
    i = lab.cell_index(TELEOP)
    _, found = shot(page, "02_teleop_1366x768", {
        "panel": f".jp-Cell >> nth={i} >> .practica-teleop",
        "live view": f".jp-Cell >> nth={i} >> {LIVE_VIEW}"}, in_viewport=True)
    assert found["live view"]["x"] >= found["panel"]["x"] + found["panel"]["width"] - 1, \
        "the live view should sit beside the panel, not under it"
    top = cell.evaluate(SCROLL_TOP)
    cell.locator(".practica-pose").click()
    page.keyboard.down("ArrowUp")
    try:
        _wait_text(cell.locator(".practica-status"), r"\(keys\)", 15)
        page.wait_for_timeout(1500)
        shot(page, "02_teleop_keys_held", {"panel": f".jp-Cell >> nth={i} >> .practica-teleop",
                                           "live view": f".jp-Cell >> nth={i} >> {LIVE_VIEW}"},
             in_viewport=True)
    finally:
        page.keyboard.up("ArrowUp")
    assert cell.evaluate(SCROLL_TOP) == top, "the keys must not scroll the notebook"
    x = float(re.search(r"x = (-?[\d.]+) m", cell.locator(".practica-pose").inner_text()).group(1))
    assert x > 0.3, "holding the up arrow should have driven the car forward"


#: the scroll position of the notebook around an element (its nearest scrolling ancestor)
SCROLL_TOP = """e => { let p = e.parentElement;
  while (p && !(p.scrollHeight > p.clientHeight && getComputedStyle(p).overflowY !== 'visible')) p = p.parentElement;
  return p ? p.scrollTop : -1; }"""
SETUP_03 = 'CODE_FILE = CODE_DIR / "potential_fields_nav.py"'   # 03's setup cell
PIECE_CHECK = 'checks.run_piece(CODE_FILE, "laser_to_world_points")'


def test_03_syntax_error_is_one_short_block_and_the_fixed_file_is_read(tmp_path, lab_server, browser):
    good = REFERENCE_SOURCE
    if not good.exists():
        pytest.skip("needs the instructor's reference controller")
    source = good.read_text()
    header_end = ") -> np.ndarray:\n    \"\"\"End points"
    assert header_end in source, "the reference's laser_to_world_points header changed"
    broken = source.replace(header_end, header_end.replace(":\n", "\n", 1), 1)  # the ':' forgotten
    work = _project(tmp_path, "03_potential_fields.ipynb", broken_student_file=broken)
    page, lab = open_lab(lab_server, browser, work, "03_potential_fields.ipynb")
    lab.run(SETUP_03)
    lab.run(PIECE_CHECK)
    check = lab.cell(PIECE_CHECK)
    err = check.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']")
    text = err.inner_text()
    assert "StudentFileError" in text and "could not load" in text and "expected ':'" in text, text
    assert "-> np.ndarray" in text and "what to fix" in text
    assert "importlib" not in text and "Traceback" not in text and len(text.strip().splitlines()) <= 6, text
    check.scroll_into_view_if_needed()
    shot(page, "03_syntax_error", {"error": f".jp-Cell >> nth={lab.cell_index(PIECE_CHECK)} >> "
                                            ".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']"})
    # the student fixes the file and runs the check cell again: it reads the file as it is now
    (work / "assignments" / "assignment3" / "potential_fields_nav.py").write_text(source)
    lab.run(PIECE_CHECK)
    out = lab.text_of(PIECE_CHECK)
    assert "2/2 passed" in out, out[-800:]


PICKER = "picker = GoalPicker(run_world"
RUN_03 = "view = ForceView(run_world"
CLICK_WHILE = "live_view.show(beside=picker)"


def test_03_speed_during_the_drive_and_goals_while_a_later_cell_blocks(tmp_path, lab_server, browser):
    page, lab = open_lab(lab_server, browser, _project(tmp_path, "03_potential_fields.ipynb"), "03_potential_fields.ipynb", env_extra={"PRACTICA_USE_REFERENCE": "1"})
    lab.run(SETUP_03)
    lab.run(PICKER)
    picker = lab.cell(PICKER)
    gmap = picker.locator(".practica-goal-map")
    gmap.wait_for(state="visible", timeout=60_000)
    assert picker.locator(".jp-OutputArea-output img").locator("visible=true").count() == 1, \
        "one map to click: the saved-notebook record is hidden while the widget shows"
    # a click outside the room (top right corner of the picture, beyond x = 16, y = 6): refused
    box = gmap.bounding_box()
    gmap.click(position={"x": box["width"] - 4, "y": 4})
    status = picker.locator(".practica-goal-status")
    refused = _wait_text(status, r"goal refused", 30)
    assert "outside the map" in refused, refused
    gmap.scroll_into_view_if_needed()
    shot(page, "03_goal_outside_the_map", {"map": f".jp-Cell >> nth={lab.cell_index(PICKER)} >> .practica-goal-map",
                                           "reason": f".jp-Cell >> nth={lab.cell_index(PICKER)} >> .practica-goal-status"})
    # a click on the map: the boxes follow it
    gmap.click(position={"x": box["width"] * 0.75, "y": box["height"] * 0.5})
    _wait_text(status, r"goal: \(", 30)
    gx = float(picker.locator(".practica-goal-x input").input_value())
    assert gx > 5.0, f"the x box should follow the click: {gx}"

    # the force view's drive, paced at 1x: 5x mid-run
    lab.run(RUN_03, wait=False)
    run = lab.cell(RUN_03)
    five = run.locator(".practica-run-controls button", has_text="5x")
    five.wait_for(state="visible", timeout=60_000)
    page.wait_for_timeout(2000)
    assert lab.busy()
    five.click()
    ended = _wait_text(run.locator(".practica-run-ended"), r"the run has ended|stopped|interrupted", 180)
    assert "played at 5x" in ended, ended
    wait_idle(lab.api, lab.token, 120)

    # click while it drives: the picker moves beside the live view it steers; the robot drives in
    # the background, and the student runs a cell that waits for it (the kernel is busy)
    lab.run(CLICK_WHILE)
    here = lab.cell(CLICK_WHILE)
    here.locator(".practica-goal-map").wait_for(state="visible", timeout=60_000)
    assert "moved to a cell below" in lab.text_of(PICKER)
    lab.add_cell_below(CLICK_WHILE, WAIT_FOR_THE_ROBOT)
    lab.run(WAIT_FOR_THE_ROBOT, wait=False)
    page.wait_for_timeout(2000)
    assert lab.busy() and lab.running(WAIT_FOR_THE_ROBOT), "the waiting cell should be running: " + lab.text_of(WAIT_FOR_THE_ROBOT)[-800:]
    # back to real time (the 5x above is the kernel's speed from then on): the drive to the new
    # goal then lasts long enough to be seen on the way
    here.locator(".practica-run-controls button", has_text="1x").click()
    here.locator(".practica-goal-x input").fill("6")
    here.locator(".practica-goal-y input").fill("-2")
    here.locator(".practica-goal-y input").press("Tab")
    here.locator(".practica-send-goal").click()
    sent = _wait_text(here.locator(".practica-goal-status"), r"goal \d+: \(6\.00, -2\.00\).*sent on /goal_pose", 30)
    # the cell still runs (its prompt), and the kernel says so too (practica.viz.responsive)
    assert lab.running(WAIT_FOR_THE_ROBOT) and lab.busy(), "the goal should have been taken while the waiting cell still ran: " \
        + lab.text_of(WAIT_FOR_THE_ROBOT)[-800:]
    page.wait_for_timeout(2500)
    i = lab.cell_index(CLICK_WHILE)
    here.locator(".practica-goal-map").scroll_into_view_if_needed()
    _, found = shot(page, "03_goal_while_a_cell_blocks", {
        "picker": f".jp-Cell >> nth={i} >> .practica-goal-picker",
        "live view": f".jp-Cell >> nth={i} >> {LIVE_VIEW}"})
    assert found["live view"]["x"] >= found["picker"]["x"] + found["picker"]["width"] - 1, \
        "the live view should sit beside the picker"
    assert abs(found["live view"]["y"] - found["picker"]["y"]) < found["picker"]["height"], \
        "the live view should sit beside the picker, not under it"
    # the waiting cell ends when the robot reaches the goal clicked while it waited
    lab.wait_done(WAIT_FOR_THE_ROBOT, 300)
    out = lab.text_of(WAIT_FOR_THE_ROBOT)
    found_goal = re.search(r"node goal \[6\.0, -2\.0\] reached True; view's goal \(([\d.]+), 6\.0, -2\.0\)", out)
    assert found_goal, out[-800:]
    t_sent = float(re.search(r"sent on /goal_pose at t = ([\d.]+) s", sent).group(1))
    t_seen = float(found_goal.group(1))
    # the status line rounds t to 0.1 s; the view must have the goal within a frame (0.1 s) after
    assert -0.05 - 1e-6 <= t_seen - t_sent <= 0.05 + 0.1 + 1e-6, \
        f"the goal sent at t = {t_sent} s reached the node's view at t = {t_seen} s (sim time)"


#: what a student types after "Click while it drives" to wait for the robot: the kernel is busy
#: while a goal is clicked, and the cell ends when the robot reaches the clicked goal
WAIT_FOR_THE_ROBOT = """reached = live_ctx.spin_until(lambda: nav.reached and tuple(nav.goal) == (6.0, -2.0), timeout_sec=120.0)
print("node goal", [float(v) for v in nav.goal], "reached", reached, end="; ")
print("view's goal", tuple(round(float(v), 3) for v in live_view.tracker.state().goals[-1]))"""


CHECK_01 = 'HELPERS = sorted({listed("/my_listener")'


def test_01_check_runs_again_after_run_all_and_the_repository_stays_clean(tmp_path, lab_server, browser):
    """01 in a copy of the instructor's repository (the notebook's source beside it, committed):
    Run All (it ends with ctx.shutdown()), then the student fixes the answers file and runs only
    the check cell again. It reads the file as it is now, needs no running simulator, and refuses
    what the file's comments forbid. Saving the notebook, run, leaves `git status` clean (the
    venv's save hook, scripts/notebook_clean.py)."""
    import subprocess

    work = tmp_path / "project"
    (work / "notebooks" / ".src").mkdir(parents=True)
    shutil.copy(ROOT / "notebooks" / "01_topics.ipynb", work / "notebooks")
    shutil.copy(ROOT / "notebooks" / ".src" / "01_topics.py", work / "notebooks" / ".src")
    shutil.copytree(ROOT / "assignments", work / "assignments", symlinks=True)  # the student's own answers
    (work / "pyproject.toml").symlink_to(ROOT / "pyproject.toml")
    git = ["git", "-C", str(work), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "notebooks"], check=True)
    subprocess.run([*git, "commit", "-qm", "generated"], check=True)
    hook = Path(sys.prefix) / "etc" / "jupyter" / "jupyter_server_config.py"
    assert hook.is_file(), f"{hook} is missing: `make setup-test` installs it (scripts/notebook_clean.py --install)"
    page, lab = open_lab(lab_server, browser, work, "01_topics.ipynb")
    page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
    page.wait_for_timeout(3000)
    wait_idle(lab.api, lab.token, 600)
    body = page.locator(".jp-Notebook").inner_text()
    assert "Traceback" not in body, body[max(0, body.find("Traceback") - 800):][:2500]
    # the student answers two topics, one of them with a name the comments forbid, and checks again
    (work / "assignments" / "assignment1" / "answers.yaml").write_text(
        "# my answers\ntopics:\n"
        "  /cmd_vel: {type: geometry_msgs/msg/Twist, publishers: [], subscribers: [/mvsim]}\n"
        "  /odom: {type: nav_msgs/msg/Odometry, publishers: [mvsim], subscribers: []}\n")
    lab.run(CHECK_01)
    out = lab.text_of(CHECK_01)
    assert "Traceback" not in out and "ShutdownError" not in out, out[-1500:]
    assert re.search(r"\b1/\d+ topics entirely right", out), out[-1500:]
    assert "node names start with '/': write /mvsim, not mvsim" in out, out[-1500:]
    lab.cell(CHECK_01).scroll_into_view_if_needed()
    shot(page, "01_check_again_after_run_all", {"check": f".jp-Cell >> nth={lab.cell_index(CHECK_01)} >> "
                                                         ".jp-Cell-outputWrapper"})
    page.evaluate("window.jupyterapp.commands.execute('docmanager:save')")
    page.wait_for_timeout(3000)
    status = subprocess.run([*git, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True,
                            check=True).stdout
    assert status == "", f"opening and running 01 should leave the repository clean: {status}"


#: a force view as notebook 03's cell shows it, with the robot 1 m from the pillar's face (its
#: circle 0.35 m from it) and 5 m from the goal: attraction 1, FIRAS repulsion 9.6 (k_rep 0.5, Q* 2 m)
FORCE_CELL = """import json
from practica.checks.assignment3 import pillar_world
from practica.viz.forces import ForceView
rep = 0.5 * (1 / 0.35 - 1 / 2.0) / 0.35**2
forces = {"attractive": (1.0, 0.0), "repulsive": (-rep, 0.0), "total": (1.0 - rep, 0.0)}
view = ForceView(pillar_world(), goal=(8.5, 0.9), title="potential fields")
view.update((3.5, 0.9, 0.0), forces, t=3.0)
view.show(live=False)
x, y = view.ax.transData.transform((3.5, 0.9))
w, h = view.fig.canvas.get_width_height()
print("ROBOT_PX", json.dumps([float(x), float(h - y), w, h]))"""


def test_03_force_arrows_are_each_at_least_20_px_at_1366x768(tmp_path, lab_server, browser):
    """The three arrows of 03's force view, measured on a screenshot of JupyterLab at 1366 x 768:
    from the robot to the farthest pixel of each arrow's colour (green attraction, red repulsion,
    the blue total drawn wide under them), each at least 20 px."""
    import json

    import nbformat
    import numpy as np
    from PIL import Image

    work = tmp_path / "project"
    (work / "notebooks").mkdir(parents=True)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(FORCE_CELL)], metadata={"kernelspec": {
        "display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}})
    nbformat.write(nb, work / "notebooks" / "forces.ipynb")
    (work / "pyproject.toml").symlink_to(ROOT / "pyproject.toml")
    page, lab = open_lab(lab_server, browser, work, "forces.ipynb", height=768)
    lab.run("view = ForceView(")
    cell = lab.cell("view = ForceView(")
    img = cell.locator(PICTURE).first
    img.wait_for(state="visible", timeout=60_000)
    img.scroll_into_view_if_needed()
    page.wait_for_timeout(500)
    rx, ry, w, h = json.loads(re.search(r"ROBOT_PX (\[.*\])", lab.text_of("view = ForceView(")).group(1))
    natural = img.evaluate("e => [e.naturalWidth, e.naturalHeight]")
    box = img.bounding_box()
    assert natural == [w, h], (natural, w, h)
    shot_path, _ = shot(page, "03_force_arrows_1366x768", {"view": f".jp-Cell >> nth={lab.cell_index('view = ForceView(')} >> {PICTURE}"},
                        in_viewport=True)
    with Image.open(shot_path) as full:
        crop = np.asarray(full.convert("RGB").crop((round(box["x"]), round(box["y"]),
                                                    round(box["x"] + box["width"]), round(box["y"] + box["height"]))),
                          dtype=float)
    sx, sy = box["width"] / w, box["height"] / h   # screen px per figure px (1 when shown at its size)
    yy, xx = np.mgrid[0:crop.shape[0], 0:crop.shape[1]]
    dist = np.hypot(xx - rx * sx, yy - ry * sy)
    lengths = {}
    for name, rgb in (("attractive", (44, 160, 44)), ("repulsive", (214, 39, 40)),
                      ("total", (0.6 * 31 + 0.4 * 255, 0.6 * 119 + 0.4 * 255, 0.6 * 180 + 0.4 * 255))):
        near = np.abs(crop - np.array(rgb)).max(axis=2) < 30
        near &= dist < 0.4 * crop.shape[1]   # the arrows at the robot, not the legend beside the map
        lengths[name] = float(dist[near].max()) if near.any() else 0.0
    assert min(lengths.values()) >= 20.0, lengths
