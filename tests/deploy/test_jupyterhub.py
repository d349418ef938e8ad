"""The class's JupyterHub (deploy/jupyterhub/), for real: two students log in through chromium,
each gets their own JupyterLab server, runs notebook 00 and the lab's corridor drive of
notebook 02, and student A's kernel cannot read student B's files.

Everything is real and on loopback: a student release built by ``build_release`` (hints
``full``); ``deploy/jupyterhub/setup_hub.py`` run as root on it, into a temporary folder: the
students' shared venv with the release installed (not editable; the servers run the release's
practica, never this checkout's), the master copy of the student files, configurable-http-proxy
from npm (cached in ``~/.cache/practica-test/chp``, so a rerun does not download it), and two
system accounts made from a roster (``useradd``, random names ``phub...``, random passwords
set with ``chpasswd``); JupyterHub itself runs from this venv (``pip install -e '.[hub]'``: it is
the hub's own Python, not the students'). The students log in on the hub's login page with
those passwords (PAM). The servers are headless (``PRACTICA_LIVE=0``): drives run as fast as
the CPU allows, not paced in real time. Teardown stops the hub (which stops the servers and the
proxy), ends whatever of the test users still runs (by pid) and removes them (``userdel -r``),
whether the test passed or not; the test itself asserts that nothing of theirs was left.

Root only (it creates users); needs /usr/bin/chromium, npm and Debian's python3-venv
(``make setup-hub`` installs them). Phase times go to ``artifacts/browser/hub/timings.txt``.
"""

from __future__ import annotations

import csv
import json
import os
import pwd
import re
import secrets
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from ..browser._lab import ARTIFACTS, CHROMIUM, CHROMIUM_ARGS, NEEDS_CHROMIUM, REPO_ROOT, _free_port
from ..conftest import _children

SETUP_HUB = REPO_ROOT / "deploy" / "jupyterhub" / "setup_hub.py"
CHP_CACHE = Path.home() / ".cache" / "practica-test" / "chp"
SHOTS = ARTIFACTS / "hub"
USER_PREFIX = "phub"
NB00 = "notebooks/00_getting_started.ipynb"
NB02 = "notebooks/02_manual_control.ipynb"
#: the corridor drive of notebook 02: the cell that plays the lab's plan and records it
DRIVE_MARKS = ("ScriptedDriver(", "ctx.record(")
#: how long a spawn, a notebook or the hub's shutdown may take on a loaded 2-core machine (s)
SPAWN_TIMEOUT_S = 240
RUN_TIMEOUT_S = 300

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.timeout(1800),
    NEEDS_CHROMIUM,
    pytest.mark.skipif(not SETUP_HUB.exists(), reason="no deploy/jupyterhub/ here"),
    pytest.mark.skipif(os.geteuid() != 0, reason="creates system users: run as root"),
    pytest.mark.skipif(not (shutil.which("npm") and shutil.which("useradd") and shutil.which("chpasswd")),
                       reason="needs npm, useradd and chpasswd (make setup-hub)"),
]

# The notebook as the page holds it: its code cells' execution counts and error outputs, and
# whether the kernel is idle. ``span``: only the cells with an index in [first, last] count.
NOTEBOOK_STATE_JS = """(span) => {
  const panel = window.jupyterapp.shell.currentWidget;
  if (!panel || !panel.content || !panel.sessionContext) return null;
  const kernel = panel.sessionContext.session ? panel.sessionContext.session.kernel : null;
  const cells = [];
  panel.content.widgets.forEach((w, i) => {
    if (w.model.type !== 'code' || (span !== null && (i < span[0] || i > span[1]))) return;
    const outs = w.model.outputs.toJSON();
    cells.push({i, count: w.model.executionCount, running: w.model.executionState === 'running',
                source: w.model.sharedModel.getSource(),
                errors: outs.filter(o => o.output_type === 'error').map(o => o.ename + ': ' + o.evalue),
                text: outs.filter(o => o.output_type === 'stream').map(o => o.text).join('')});
  });
  return {path: panel.context.path, kernel: kernel ? kernel.status : null, cells};
}"""
# Done: the kernel is idle and every counted cell ran, or one failed (the rest are then skipped).
FINISHED_JS = "(span) => { const state = (" + NOTEBOOK_STATE_JS + """)(span);
  if (!state || state.kernel !== 'idle') return false;
  return state.cells.every(c => c.count !== null && !c.running) || state.cells.some(c => c.errors.length);
}"""
#: the widget manager's setting as a student's JupyterLab serves it (the venv's overrides.json)
WIDGET_SETTINGS = "lab/api/settings/@jupyter-widgets/jupyterlab-manager:plugin"


@dataclass
class Student:
    name: str
    password: str = ""
    page: object = None

    @property
    def home(self) -> Path:
        return Path(pwd.getpwnam(self.name).pw_dir)

    @property
    def uid(self) -> int:
        return pwd.getpwnam(self.name).pw_uid


@dataclass
class Hub:
    url: str
    prefix: Path
    proc: subprocess.Popen
    log: Path
    students: list[Student]
    timings: dict[str, float] = field(default_factory=dict)
    proxy_pids: list[int] = field(default_factory=list)

    def stop(self) -> None:
        """SIGTERM, as systemd stops it: the hub stops every server and its proxy, then exits."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=120)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=30)


def _processes_of(uids: set[int]) -> list[tuple[int, str]]:
    """(pid, command line) of every live process whose real uid is one of ``uids`` (a zombie,
    dead and waiting for its parent to collect its exit status, runs nothing: not counted)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            status = dict(line.split(":", 1) for line in Path(f"/proc/{entry}/status").read_text().splitlines()
                          if ":" in line)
            uid = int(status["Uid"].split()[0])
            if uid in uids and not status["State"].strip().startswith("Z"):
                cmd = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                found.append((int(entry), cmd.strip()))
        except (OSError, KeyError, ValueError):
            continue
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_gone(pids: list[int], timeout: float) -> list[int]:
    deadline = time.monotonic() + timeout
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.2)
    return [p for p in pids if _alive(p)]


def _wait_http(url: str, proc: subprocess.Popen, log: Path, timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2) as r:  # noqa: S310 - loopback only
                json.loads(r.read())
                return
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"JupyterHub did not answer on {url}:\n" + log.read_text(errors="replace")[-4000:])
            time.sleep(0.3)


def _remove_user(name: str) -> None:
    """End the user's processes (by pid), then ``userdel -r`` (the account, its home, its mail)."""
    try:
        uid = pwd.getpwnam(name).pw_uid
    except KeyError:
        return
    for pid, _ in _processes_of({uid}):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    _wait_gone([p for p, _ in _processes_of({uid})], 15)
    subprocess.run(["userdel", "-r", name], capture_output=True, text=True)


@pytest.fixture()
def hub():
    """A running hub for two new students (``Hub``); everything removed afterwards."""
    pytest.importorskip("jupyterhub", reason="the hub's Python needs jupyterhub: pip install -e '.[hub]'")
    from practica.course.release import build_release

    work = Path(tempfile.mkdtemp(prefix="practica-hub-test-"))
    work.chmod(0o755)  # the students' venv lives under it: they must be able to reach it
    students = [Student(f"{USER_PREFIX}{secrets.token_hex(4)}") for _ in range(2)]
    proc, log_file = None, None
    try:
        timings: dict[str, float] = {}
        t0 = time.monotonic()
        release = work / "release"
        build_release(release, hints="full")
        timings["build the release"] = time.monotonic() - t0

        roster = work / "roster.csv"
        roster.write_text("id,name,email\n" + "".join(
            f"{s.name},Test Student {i},{s.name}@example.org\n" for i, s in enumerate(students)))
        port, hub_port, proxy_port = _free_port(), _free_port(), _free_port()
        prefix = work / "hub"
        t0 = time.monotonic()
        setup_log = work / "setup_hub.log"
        with setup_log.open("wb") as out:
            done = subprocess.run(
                [sys.executable, str(SETUP_HUB), "--release", str(release), "--roster", str(roster),
                 "--prefix", str(prefix), "--hub-python", sys.executable, "--chp-dir", str(CHP_CACHE),
                 "--bind-url", f"http://127.0.0.1:{port}", "--hub-port", str(hub_port),
                 "--proxy-api-port", str(proxy_port), "--env", "PRACTICA_LIVE=0",
                 "--server-arg=--LabApp.expose_app_in_browser=True"],
                stdout=out, stderr=subprocess.STDOUT, cwd=work)
        assert done.returncode == 0, "setup_hub.py failed:\n" + setup_log.read_text(errors="replace")[-4000:]
        timings["setup_hub.py (venv, release, proxy, users)"] = time.monotonic() - t0
        with (prefix / "passwords.csv").open(newline="") as f:
            passwords = {row["id"]: row["password"] for row in csv.DictReader(f)}
        for s in students:
            s.password = passwords[s.name]

        t0 = time.monotonic()
        log_file = work / "jupyterhub.log"
        log = log_file.open("wb")
        env = {k: v for k, v in os.environ.items() if k not in ("PYTEST_CURRENT_TEST", "CI")}
        proc = subprocess.Popen([sys.executable, "-m", "jupyterhub", "-f", str(prefix / "jupyterhub_config.py")],
                                cwd=prefix / "state", stdout=log, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)
        log.close()
        url = f"http://127.0.0.1:{port}"
        _wait_http(f"{url}/hub/api/", proc, log_file)
        timings["start the hub"] = time.monotonic() - t0
        the_hub = Hub(url=url, prefix=prefix, proc=proc, log=log_file, students=students, timings=timings)
        the_hub.proxy_pids = [p for p in _children(proc.pid)
                              if b"configurable-http-proxy" in Path(f"/proc/{p}/cmdline").read_bytes()]
        yield the_hub
    finally:
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=120)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
        for s in students:
            _remove_user(s.name)
        if log_file is not None and log_file.exists():
            SHOTS.mkdir(parents=True, exist_ok=True)
            shutil.copy(log_file, SHOTS / "jupyterhub.log")
        shutil.rmtree(work, ignore_errors=True)
        left = [s.name for s in students if _user_exists(s.name)]
        assert not left, f"test users not removed: {left}"


def _user_exists(name: str) -> bool:
    try:
        pwd.getpwnam(name)
    except KeyError:
        return False
    return True


def _log_in(context, hub: Hub, student: Student) -> None:
    """The hub's login page, as a student types it; the spawn starts behind the redirect."""
    page = context.new_page()
    page.goto(f"{hub.url}/hub/login", timeout=60_000)
    page.fill("#username_input", student.name)
    page.fill("#password_input", student.password)
    page.click("#login_submit", no_wait_after=True)
    student.page = page


def _wait_lab(hub: Hub, student: Student, path: str) -> None:
    page = student.page
    page.wait_for_url(f"**/user/{student.name}/lab/**", timeout=SPAWN_TIMEOUT_S * 1000)
    page.wait_for_function(f"() => window.jupyterapp && window.jupyterapp.shell.currentWidget "
                           f"&& window.jupyterapp.shell.currentWidget.context "
                           f"&& window.jupyterapp.shell.currentWidget.context.path === {json.dumps(path)} "
                           f"&& window.jupyterapp.shell.currentWidget.sessionContext.session "
                           f"&& window.jupyterapp.shell.currentWidget.sessionContext.session.kernel "
                           f"&& window.jupyterapp.shell.currentWidget.sessionContext.session.kernel.status === 'idle'",
                           timeout=SPAWN_TIMEOUT_S * 1000, polling=500)


def _start(student: Student, command: str, upto: int | None = None) -> None:
    """Run ``command`` (run-all; or, with ``upto``, the cells up to that one) without waiting."""
    if upto is None:
        student.page.evaluate(f"() => {{ window.jupyterapp.commands.execute('{command}'); }}")
    else:  # select the cells from the first through the drive, and run the selection
        student.page.evaluate("""(i) => { const nb = window.jupyterapp.shell.currentWidget.content;
            nb.activeCellIndex = 0;
            nb.deselectAll();
            nb.extendContiguousSelectionTo(i);
            window.jupyterapp.commands.execute('notebook:run-cell'); }""", upto)


def _finished(student: Student, span: tuple[int, int] | None = None) -> dict:
    """The notebook's state once the run of its cells in ``span`` (default: all) is over; or the
    test fails, showing where it stood."""
    page = student.page
    page.wait_for_timeout(1000)
    try:
        page.wait_for_function(FINISHED_JS, arg=span, timeout=RUN_TIMEOUT_S * 1000, polling=500)
    except Exception:  # playwright's TimeoutError
        page.screenshot(path=str(SHOTS / f"{student.name}_unfinished.png"))
        state = page.evaluate(NOTEBOOK_STATE_JS, span)
        pytest.fail(f"{student.name}: the run did not finish within {RUN_TIMEOUT_S} s: kernel "
                    f"{state and state['kernel']}, cells (index, count, running, errors): "
                    f"{state and [(c['i'], c['count'], c['running'], c['errors']) for c in state['cells']]}")
    return page.evaluate(NOTEBOOK_STATE_JS, span)


def _no_errors(student: Student, state: dict, what: str) -> None:
    failed = [(c["i"], c["errors"]) for c in state["cells"] if c["errors"]]
    assert not failed, f"{student.name}, {what}: errors in cells {failed}"
    not_run = [c["i"] for c in state["cells"] if c["count"] is None]
    assert not not_run, f"{student.name}, {what}: cells {not_run} did not run"


def _probe(other: Student) -> str:
    """What student A's kernel runs: read B's home, B's drive, a file B left world-readable,
    A's own drive; try to change the library; say where practica came from."""
    theirs = other.home / "practica" / "outputs"
    return f"""\
import importlib.util, json, os, pathlib, sys
import practica
def attempt(action):
    try:
        return ["ok", action()]
    except OSError as e:
        return [type(e).__name__, e.errno, e.filename]
other = pathlib.Path({str(other.home)!r})
print("PROBE", json.dumps({{
    "list_other_home": attempt(lambda: sorted(os.listdir(other))),
    "read_other_drive": attempt(lambda: len(pathlib.Path({str(theirs / '02_drive.mcap')!r}).read_bytes())),
    "read_other_open_file": attempt(lambda: pathlib.Path({str(theirs / 'left_open.txt')!r}).read_text()),
    "read_own_drive": attempt(lambda: len((pathlib.Path.home() / "practica/outputs/02_drive.mcap").read_bytes())),
    "change_library": attempt(lambda: open(practica.__file__, "a").close()),
    "practica": practica.__file__,
    "practica_instructor": importlib.util.find_spec("practica_instructor") is not None,
    "uid": os.getuid(), "cwd": os.getcwd(),
}}))
"""


def _run_probe(student: Student, code: str) -> dict:
    index = student.page.evaluate("""(code) => {
        const nb = window.jupyterapp.shell.currentWidget.content;
        nb.model.sharedModel.insertCell(nb.model.cells.length, {cell_type: 'code', source: code});
        nb.activeCellIndex = nb.widgets.length - 1;
        window.jupyterapp.commands.execute('notebook:run-cell');
        return nb.widgets.length - 1; }""", code)
    state = _finished(student, (index, index))
    cell = state["cells"][-1]
    assert cell["i"] == index and not cell["errors"], cell
    line = next(ln for ln in cell["text"].splitlines() if ln.startswith("PROBE "))
    panel = student.page.evaluate("() => { const panel = window.jupyterapp.shell.currentWidget; "
                                  "panel.content.scrollToCell(panel.content.activeCell); return panel.id; }")
    student.page.wait_for_timeout(500)
    student.page.locator(f"[id='{panel}'] .jp-Cell.jp-mod-active").screenshot(
        path=str(SHOTS / "cross_read_refused.png"))
    return json.loads(line[len("PROBE "):])


def test_two_students_run_the_lab_and_cannot_read_each_other(hub: Hub, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api", reason="pip install playwright (test extra)")
    a, b = hub.students
    SHOTS.mkdir(parents=True, exist_ok=True)
    timings = hub.timings
    b.home.chmod(0o755)  # as useradd leaves a home where HOME_MODE is unset: the hub must close it
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            t0 = time.monotonic()
            for s in (a, b):  # one browser context each: their own cookies, as two laptops
                _log_in(browser.new_context(viewport={"width": 1400, "height": 1000}), hub, s)
            for s in (a, b):
                _wait_lab(hub, s, NB00)
                assert s.page.url.startswith(f"{hub.url}/user/{s.name}/lab/"), s.page.url
            timings["log in, spawn both servers, open notebook 00"] = time.monotonic() - t0
            for s in (a, b):
                assert (s.home / "practica" / "assignments").is_dir(), f"{s.name}: no student files in the home"
                assert stat.S_IMODE(s.home.stat().st_mode) == 0o700, f"{s.name}: home not private"
                answer = s.page.request.get(f"{hub.url}/user/{s.name}/{WIDGET_SETTINGS}")
                assert answer.ok, answer.status
                schema = answer.json()["schema"]["properties"]["saveState"]
                assert schema["default"] is True, f"{s.name}: widget state is not saved with the notebook"

            t0 = time.monotonic()
            for s in (a, b):
                _start(s, "notebook:run-all-cells")
            for s in (a, b):
                state = _finished(s)
                _no_errors(s, state, NB00)
                assert f"project: {s.home / 'practica'}" in state["cells"][0]["text"], state["cells"][0]["text"]
                s.page.screenshot(path=str(SHOTS / f"00_ran_{'ab'[(a, b).index(s)]}.png"))
            timings["run notebook 00 (both)"] = time.monotonic() - t0

            t0 = time.monotonic()
            drive = {}
            for s in (a, b):
                s.page.evaluate(f"() => {{ window.jupyterapp.commands.execute('docmanager:open', {{path: {json.dumps(NB02)}}}); }}")
            for s in (a, b):
                _wait_lab(hub, s, NB02)
                cells = s.page.evaluate(NOTEBOOK_STATE_JS, None)["cells"]
                drive[s.name] = next(c["i"] for c in cells if all(m in c["source"] for m in DRIVE_MARKS))
                _start(s, "", upto=drive[s.name])
            for s in (a, b):
                state = _finished(s, (0, drive[s.name]))
                _no_errors(s, state, f"{NB02} through the drive (cell {drive[s.name]})")
                ran = state["cells"][-1]
                assert ran["i"] == drive[s.name] and "plan finished: True" in ran["text"], ran["text"]
                assert (s.home / "practica" / "outputs" / "02_drive.mcap").stat().st_size > 0
            timings["run notebook 02 through the corridor drive (both)"] = time.monotonic() - t0

            # a file B made world-readable: only B's private home keeps A out of it
            left_open = b.home / "practica" / "outputs" / "left_open.txt"
            left_open.write_text("B's notes\n")
            os.chown(left_open, b.uid, pwd.getpwnam(b.name).pw_gid)
            left_open.chmod(0o644)
            t0 = time.monotonic()
            seen = _run_probe(a, _probe(b))
            timings["A's kernel tries B's files"] = time.monotonic() - t0
        finally:
            browser.close()

    other_drive = str(b.home / "practica" / "outputs" / "02_drive.mcap")
    assert seen["uid"] == a.uid and seen["cwd"] == str(a.home / "practica" / "notebooks"), seen
    assert seen["list_other_home"] == ["PermissionError", 13, str(b.home)], seen
    assert seen["read_other_drive"] == ["PermissionError", 13, other_drive], seen
    assert seen["read_other_open_file"] == ["PermissionError", 13, str(left_open)], seen
    assert seen["read_own_drive"][0] == "ok" and seen["read_own_drive"][1] > 0, seen
    # the library is the release's, installed in the shared venv, and no student can change it
    student_venv = Path(json.loads((hub.prefix / "hub.json").read_text())["student_venv"])
    assert Path(seen["practica"]).is_relative_to(student_venv), seen["practica"]
    assert not Path(seen["practica"]).is_relative_to(REPO_ROOT), seen["practica"]
    assert seen["change_library"] == ["PermissionError", 13, seen["practica"]], seen
    assert seen["practica_instructor"] is False

    t0 = time.monotonic()
    uids = {a.uid, b.uid}
    hub.stop()
    left = _processes_of(uids)
    if left:  # the hub's SIGINT/SIGTERM to a server is asynchronous at the very end: a grace period
        _wait_gone([p for p, _ in left], 30)
        left = _processes_of(uids)
    timings["stop the hub (servers, proxy)"] = time.monotonic() - t0
    log = hub.log.read_text(errors="replace")
    for s in (a, b):  # start_student_server.py, as each student: their files, their numba cache
        copied = re.search(rf"\[practica-hub {s.name}\] (\d+) student file\(s\) copied into ~/practica", log)
        assert copied and int(copied.group(1)) > 0, f"{s.name}: no student files copied at the first start"
        seeded = re.search(rf"\[practica-hub {s.name}\] (\d+) compiled simulator kernel file", log)
        assert seeded and int(seeded.group(1)) > 0, f"{s.name}: the numba cache was not seeded"
    assert hub.proc.returncode is not None
    assert not left, f"processes of the test users outlived the hub: {left}"
    assert hub.proxy_pids and not _wait_gone(hub.proxy_pids, 30), "configurable-http-proxy outlived the hub"
    report = "\n".join(f"{v:7.1f} s  {k}" for k, v in timings.items())
    (SHOTS / "timings.txt").write_text(report + "\n")
    print("\n" + report)
