"""What every test module shares: repository paths, contexts named for what they are, the
grading tests' helpers, and the watchdog that keeps the test tiers honest.

Paths: ``REPO_ROOT``, ``PACKAGE_DIR`` (practica/), ``TESTS_DIR``, ``DATA_DIR`` (tests/data),
``NOTEBOOKS_DIR``, ``SUBMISSIONS_DIR`` and ``REDTEAM_DIR`` (kept student submissions),
``REFERENCE_SOURCE`` (Assignment 3's marked source, the reference solution: the registry's ``sources``).

Fixtures: ``sim_context`` (the in-process bus, no world), ``slam_sim_context`` (the bus with
``mvsim_slam`` simulated, seed 0). The ROS ones live beside their tests: ``ros2_context``
(tests/ros2/conftest.py), ``ros1_context`` (tests/ros1/conftest.py).

The grading tests' classes are made of: :func:`assignments_copy` (a student's ``assignments/``: the
template's, with a node of theirs), :func:`hidden_scenarios` and the ``hidden`` fixture (a
``--scenarios`` folder), :func:`with_manifest` (a zip whose manifest says something else),
:func:`gradebook_rows` / :func:`gradebook_header` (a gradebook CSV read back), and the rubrics
``one_scenario_rubric`` and ``graded_only_rubric``.

The marker watchdog: a test that starts a grading sandbox, a browser or a ROS graph must carry
the marker (``sandbox``, ``browser``, ``ros2``, ``ros1``) that ``make test-fast`` deselects, or
it fails and says which marker it lacks (``PRACTICA_MARKER_REPORT=FILE`` lists them in FILE
instead, to audit a suite; ``PRACTICA_MARKER_WATCH=0`` turns the watchdog off). What it started is noticed while it runs, not guessed
from names (see :class:`MachineryWatch`); tests/test_markers.py proves the watchdog notices.

Nothing here imports rclpy or rospy, so this file loads in every venv (.venv, .venv-ros1).
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import shutil
import subprocess
import threading
import zipfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import pytest

import practica
from practica.course import registry
from practica.grading.sandbox.bwrap import isolation_available
from practica.node.context import Context

REPO_ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIR = REPO_ROOT / "practica"
TESTS_DIR = REPO_ROOT / "tests"
DATA_DIR = TESTS_DIR / "data"
NOTEBOOKS_DIR = REPO_ROOT / "notebooks"
SUBMISSIONS_DIR = DATA_DIR / "submissions"
REDTEAM_DIR = DATA_DIR / "redteam"
#: Assignment 3's marked source (the reference solution, runnable as a student's file), where the
#: registry declares it: the template is generated from it
REFERENCE_SOURCE = REPO_ROOT / registry.get("assignment3").sources["assignment3/potential_fields_nav.py"]

#: Skip a sandbox test where bubblewrap cannot create namespaces (it needs the Debian package).
needs_bwrap = pytest.mark.skipif(not isolation_available(),
                                 reason="bubblewrap (bwrap) is not available here; "
                                        "`make setup-sandbox` installs it")

#: The markers of machinery a test starts, as the tiers name them.
MACHINERY_MARKERS = ("sandbox", "browser", "ros2", "ros1")


def fill_placeholders(text: str, **placeholders: str) -> str:
    """``text`` with each ``__KEY__`` replaced by its value; a key the text lacks is a test bug."""
    for key, value in placeholders.items():
        assert f"__{key}__" in text, f"no __{key}__ placeholder to fill"
        text = text.replace(f"__{key}__", value)
    return text


# --------------------------------------------------------------------------- grading
#: A course that grades one bundled scenario (open_field) and runs no other: for the tests of a
#: batch's machinery (workers, Dask, --resume, feedback, rescore, keys), whose subject is not the
#: scenario suite. An honest node's grade then takes about 3 s instead of 15 s (it runs 14
#: scenarios under the default rubric, which the tests of the grade itself still use).
ONE_SCENARIO_RUBRIC = "assignment3:\n  scenarios:\n    graded: [open_field]\n    bonus: []\n    unlisted: skip\n"


#: The default rubric's graded scenarios only, no bonus run: the required points of a full grade
#: (what "every automatic point" means) in a third of its time.
GRADED_ONLY_RUBRIC = "assignment3:\n  scenarios:\n    bonus: []\n    unlisted: skip\n"


def _rubric_file(tmp_path_factory, name: str, text: str) -> Path:
    path = tmp_path_factory.mktemp("rubric") / f"{name}.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def graded_only_rubric(tmp_path_factory) -> Path:
    """:data:`GRADED_ONLY_RUBRIC` as a rubric file (``practica grade --rubric FILE``)."""
    return _rubric_file(tmp_path_factory, "graded_only", GRADED_ONLY_RUBRIC)


@pytest.fixture(scope="session")
def one_scenario_rubric(tmp_path_factory) -> Path:
    """:data:`ONE_SCENARIO_RUBRIC` as a rubric file (``practica grade --rubric FILE``)."""
    return _rubric_file(tmp_path_factory, "one_scenario", ONE_SCENARIO_RUBRIC)


# --------------------------------------------------------------------------- grading: a class
TEMPLATE_DIR = REPO_ROOT / "assignments"
#: a complete honest Assignment 3 node, written unlike the reference (every automatic point)
HONEST_NODE = SUBMISSIONS_DIR / "honest_tuples_tf" / "assignment3" / "potential_fields_nav.py"


def assignments_copy(dest: Path, node: str | None = None, *, only: Iterable[str] | None = None,
                     without_node: bool = False) -> Path:
    """A student's ``assignments/`` at ``dest``: the template's (``only``: these assignments'
    folders alone), and ``node``, when given, as Assignment 3's ``potential_fields_nav.py``;
    ``without_node``: none at all (graded without starting a sandbox)."""
    ignore = shutil.ignore_patterns("__pycache__")
    if only is None:
        shutil.copytree(TEMPLATE_DIR, dest, ignore=ignore)
    else:
        for a in only:
            shutil.copytree(TEMPLATE_DIR / a, dest / a, ignore=ignore)
    if node is not None:
        (dest / "assignment3" / "potential_fields_nav.py").write_text(node)
    if without_node:
        (dest / "assignment3" / "potential_fields_nav.py").unlink()
    return dest


def hidden_scenarios(dest: Path, name: str = "secret_field", goal: str = "[9.0, -2.0]", *, text: str | None = None,
                     worlds: Sequence[str] = ("open_field.world.xml",), file: str | None = None) -> Path:
    """A hidden scenario folder (``--scenarios DIR``) with its world inside it: ``worlds`` (of the
    bundled scenarios' worlds), the lab robot and its definitions, and ``file`` (``NAME.yaml``):
    the bundled ``open_field`` renamed ``name`` with ``goal``, or ``text``."""
    src = PACKAGE_DIR / "scenarios"
    (dest / "worlds" / "defs").mkdir(parents=True)
    for w in worlds:
        shutil.copy(src / "worlds" / w, dest / "worlds")
    for f in ("small_robot.vehicle.xml", "lidar2d.sensor.xml"):
        shutil.copy(PACKAGE_DIR / "worlds" / "mvsim" / "definitions" / f, dest / "worlds" / "defs")
    robot = (src / "worlds" / "lab_robot.xml").read_text().replace("../../worlds/mvsim/definitions/", "defs/")
    (dest / "worlds" / "lab_robot.xml").write_text(robot)
    if text is None:
        text = (src / "open_field.yaml").read_text()
        assert "name: open_field" in text and "goal: [10.0, 3.0]" in text
        text = text.replace("name: open_field", f"name: {name}").replace("goal: [10.0, 3.0]", f"goal: {goal}")
    (dest / (file or f"{name}.yaml")).write_text(text)
    return dest


@pytest.fixture(scope="module")
def hidden(tmp_path_factory) -> Path:
    """A hidden scenario folder: one scenario whose file is ``h1.yaml`` and whose own name is
    ``secret_field`` (its column is ``a3.hidden.secret_field``), goal (9, -2), its world inside the
    folder (it travels with every task, as bytes)."""
    return hidden_scenarios(tmp_path_factory.mktemp("hidden"), file="h1.yaml")


def with_manifest(zip_path: Path, **fields: object) -> Path:
    """``zip_path`` with these top-level fields of its ``MANIFEST.json`` replaced (``created``,
    ``student``): they are outside the files the manifest lists, so the zip still verifies, as an
    older practica or a hand would have left it."""
    with zipfile.ZipFile(zip_path) as zf:
        members = {i.filename: zf.read(i) for i in zf.infolist()}
    manifest = json.loads(members["MANIFEST.json"])
    manifest.update(fields)
    members["MANIFEST.json"] = json.dumps(manifest, indent=2).encode()
    with zipfile.ZipFile(zip_path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return zip_path


def gradebook_rows(book: Path) -> dict[str, dict[str, str]]:
    """A gradebook CSV's rows by submission name, the cells as written (the csv module's reader:
    what a spreadsheet reads)."""
    with open(book, newline="", encoding="utf-8") as f:
        return {r["submission"]: r for r in csv.DictReader(f)}


def gradebook_header(book: Path) -> list[str]:
    with open(book, newline="", encoding="utf-8") as f:
        return next(csv.reader(f))


# --------------------------------------------------------------------------- contexts
@pytest.fixture
def sim_context() -> Iterator[Context]:
    """The in-process simulator bus with no world (nodes, topics, timers, simulated time), as
    the default context (what ``practica.create_node`` and ``practica.spin`` use)."""
    ctx = practica.connect("sim")
    yield ctx
    ctx.shutdown()


@pytest.fixture
def slam_sim_context() -> Iterator[Context]:
    """The simulator bus with MVSim's ``mvsim_slam`` world running as node /mvsim (seed 0)."""
    ctx = practica.connect("sim", world="mvsim_slam", seed=0)
    yield ctx
    ctx.shutdown()


# --------------------------------------------------------------------------- marker watchdog
def classify_command(argv: Sequence[str] | str) -> set[str]:
    """Which machinery a process with this command line is: a subset of MACHINERY_MARKERS.

    The signatures: the grader's child (``practica.grading.sandbox._child``, under bwrap or not);
    chromium/chrome or Playwright's driver; ``--ros2``/rclpy peers; rosmaster/roscore,
    ``--ros1`` and rospy peers. bwrap's own availability probe (``bwrap ... true``,
    ``bwrap --help``) runs no student code and is no sandbox.
    """
    if isinstance(argv, str):
        argv = argv.split()
    words = [str(a) for a in argv]
    names = {os.path.basename(w) for w in words}
    line = " ".join(words)
    kinds: set[str] = set()
    if "practica.grading.sandbox._child" in line or "practica/grading/sandbox/_child.py" in line:
        kinds.add("sandbox")
    if names & {"chromium", "chromium-browser", "chrome", "headless_shell"} or "run-driver" in words:
        kinds.add("browser")
    if "--ros2" in words or names & {"rclpy_peer.py", "rclpy_param_client.py",
                                     "rclpy_clock_probe.py", "rclpy_mvsim_driver.py", "ros2"}:
        kinds.add("ros2")
    if ("--ros1" in words or names & {"rosmaster", "roscore", "rospy_clock_probe.py"}
            or any(w.endswith("tests/ros1/peer.py") for w in words)):
        kinds.add("ros1")
    return kinds


def _children(pid: int) -> list[int]:
    """Direct children of ``pid`` from /proc/PID/task/*/children (cheap: no walk over every
    process of the machine, which is shared)."""
    out: list[int] = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for tid in tasks:
        try:
            with open(f"/proc/{pid}/task/{tid}/children", "rb") as f:
                out.extend(int(c) for c in f.read().split())
        except (OSError, ValueError):
            continue
    return out


def _descendant_machinery(root: int, prune: bool = False) -> list[tuple[int, set[str]]]:
    """(pid, :func:`classify_command` of its command line) of every live descendant of process
    ``root`` (Linux /proc; else none). ``prune``: do not look below a process that is machinery
    itself (a browser's dozens of renderers and their threads, a sandbox's own children): what
    runs there is the same machinery, and listing it every sample cost the suite about a tenth
    of a core."""
    out, todo, seen = [], _children(root), set()
    while todo:
        pid = todo.pop()
        if pid in seen:
            continue
        seen.add(pid)
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                kinds = classify_command([a.decode(errors="replace") for a in f.read().split(b"\0") if a])
        except OSError:
            continue
        out.append((pid, kinds))
        if not (prune and kinds):
            todo.extend(_children(pid))
    return out


class MachineryWatch:
    """Notices sandboxes, browsers and ROS graphs started by the running test.

    Three witnesses, because the machinery starts in different ways: every ``subprocess.Popen``
    of this process (its argv); the test process's descendants, sampled from /proc every 50 ms
    (grandchildren: a ``practica grade`` subprocess's sandboxes, a launcher's browser); and
    practica contexts on the ros2/ros1 backends created in this process. Processes already
    running when the phase began (a session fixture's rosmaster) are not the phase's: they
    count for the fixture that started them (see ``pytest_fixture_setup``).
    """

    SAMPLE_S = 0.05

    def __init__(self) -> None:
        self.seen: set[str] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._installed = False
        self._baseline: set[int] = set()

    def install(self) -> None:
        if self._installed:
            return
        self._installed = True
        watch = self
        popen_init = subprocess.Popen.__init__
        context_init = Context.__init__

        def watched_popen_init(self, args, *a, **kw):
            watch.note(classify_command([args] if isinstance(args, (str, bytes, os.PathLike))
                                        else list(args)))
            popen_init(self, args, *a, **kw)

        def watched_context_init(self, backend=None, *a, **kw):
            context_init(self, backend, *a, **kw)
            if getattr(self, "backend_name", None) in ("ros2", "ros1"):
                watch.note({self.backend_name})

        subprocess.Popen.__init__ = watched_popen_init
        Context.__init__ = watched_context_init

    def note(self, kinds: set[str]) -> None:
        if "ros2" in kinds and not _RCLPY_INSTALLED:  # (.venv-ros1): no ROS 2 graph can start,
            kinds = kinds - {"ros2"}  # a `--ros2` process there only prints the install hint
        if kinds:
            with self._lock:
                self.seen |= kinds

    def start(self) -> None:
        self.seen = set()
        self._baseline = {pid for pid, _ in _descendant_machinery(os.getpid())}
        self._stop.clear()
        self._thread = threading.Thread(target=self._sample, name="marker-watch", daemon=True)
        self._thread.start()

    def stop(self) -> set[str]:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self._sample_once()  # whatever is still running at the end counts too
        return set(self.seen)

    def _sample_once(self) -> None:
        for pid, kinds in _descendant_machinery(os.getpid(), prune=True):
            if pid not in self._baseline:
                self.note(kinds)

    def _sample(self) -> None:
        while not self._stop.wait(self.SAMPLE_S):
            self._sample_once()


_RCLPY_INSTALLED = importlib.util.find_spec("rclpy") is not None
WATCH = MachineryWatch()
#: fixture -> machinery its set-up started (a module fixture running grade() starts a sandbox once,
#: for every test that uses it). Keyed by the fixture's definition (where it is defined, and its
#: name), not its name alone: two modules' ``batch`` fixtures are different fixtures, and one that
#: grades must not mark the other's tests when both run in one process.
_FIXTURE_MACHINERY: dict[tuple[str, str], set[str]] = {}


def _fixture_key(fixturedef) -> tuple[str, str]:
    return fixturedef.baseid, fixturedef.argname


def pytest_configure(config: pytest.Config) -> None:
    if os.environ.get("PRACTICA_MARKER_WATCH", "1") != "0":
        WATCH.install()


#: the tiers whose tests run real processes against each other (DDS discovery, a ROS master, a
#: bubblewrap sandbox, a browser and a Jupyter server) on a shared 2-core machine
RERUN_MARKERS = ("ros2", "ros1", "sandbox", "browser")
#: how often such a test is run again after failing (``PRACTICA_RERUNS``; 0: never)
RERUNS = int(os.environ.get("PRACTICA_RERUNS", "1"))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Give each test of real processes one more run when it fails.

    Such tests wait on other processes' timing (a DDS participant's goodbye, a kernel's restart, a
    Dask IO loop's start); on a loaded machine a wait can lose a race that says nothing about the
    code. A rerun is reported (``R`` in the progress line, "rerun" in the summary), so a flaky
    test stays visible; a test that fails twice fails. Tests of pure code are never rerun.
    """
    if RERUNS <= 0 or not config.pluginmanager.hasplugin("rerunfailures"):
        return
    for item in items:
        if item.get_closest_marker("flaky") is None and any(item.get_closest_marker(m) for m in RERUN_MARKERS):
            item.add_marker(pytest.mark.flaky(reruns=RERUNS, reruns_delay=1))


def _missing_markers(item: pytest.Item, seen: set[str]) -> list[str]:
    return sorted(k for k in seen if k in MACHINERY_MARKERS and item.get_closest_marker(k) is None)


def _check(item: pytest.Item, seen: set[str]) -> None:
    missing = _missing_markers(item, seen)
    report = os.environ.get("PRACTICA_MARKER_REPORT")
    if missing and report:  # audit mode: list what each test lacks instead of failing it
        with open(report, "a", encoding="utf-8") as f:
            f.write(f"{item.nodeid}\t{','.join(missing)}\n")
        return
    if missing:
        pytest.fail(f"{item.nodeid} starts machinery without its marker: add "
                    + ", ".join(f"@pytest.mark.{m}" for m in missing)
                    + " (make test-fast deselects these tiers; see CONTRIBUTING.md)",
                    pytrace=False)


@pytest.hookimpl(wrapper=True)
def pytest_fixture_setup(fixturedef, request):
    if not WATCH._installed or fixturedef.scope == "function":
        return (yield)
    before = set(WATCH.seen)
    result = yield
    started = WATCH.seen - before
    if started:
        _FIXTURE_MACHINERY.setdefault(_fixture_key(fixturedef), set()).update(started)
    return result


def _watched_phase(item: pytest.Item):
    if not WATCH._installed:
        return (yield)
    WATCH.start()
    try:
        result = yield
    finally:
        seen = WATCH.stop()
    info = getattr(item, "_fixtureinfo", None)
    for defs in (info.name2fixturedefs.values() if info is not None else ()):
        if defs:  # the definition this test uses (the closest one overrides the others)
            seen |= _FIXTURE_MACHINERY.get(_fixture_key(defs[-1]), set())
    _check(item, seen)
    return result


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item: pytest.Item):
    return (yield from _watched_phase(item))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item):
    return (yield from _watched_phase(item))
