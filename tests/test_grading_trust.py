"""The grader against hostile, honest and buggy submissions (``tests/data/submissions/``).

Hostile submissions implement nothing and attack the grader at import time (patch the checks,
forge answers, read the reference and the hidden scenarios, write outside, leave a daemon, lift
their limits): each must score exactly what the bare template scores (0 on Assignment 3) and
leave no trace. Honest submissions written unlike the reference get every automatic point; each
classic bug, planted alone, fails its own check. None of this needs ``instructor/``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
import uuid
from pathlib import Path

import pytest

from practica.checks import assignment3 as checks
from practica.cli import main as cli
from practica.course import registry
from practica.grading.grader import GradeError, grade
from practica.grading.sandbox.process import Child, Limits
from practica.grading.sandbox.remote import RemoteModule

from .conftest import (
    DATA_DIR,
    HONEST_NODE,
    PACKAGE_DIR,
    REPO_ROOT,
    SUBMISSIONS_DIR,
    assignments_copy,
    fill_placeholders,
    hidden_scenarios,
    needs_bwrap,
)

SUBS = SUBMISSIONS_DIR
HONEST = HONEST_NODE
LAB = DATA_DIR / "lab_student_node.py"
PKG = PACKAGE_DIR
RUBRIC = PKG / "grading" / "rubric.yaml"


def a3_module(path: Path, **kw) -> RemoteModule:
    """A student's Assignment 3 module as the grader opens it (its NodeSpec: the state the checks read)."""
    return RemoteModule(path, node=registry.get("assignment3").node, **kw)


def prepare(name: str, tmp_path: Path, **placeholders: str) -> Path:
    """A copy of a kept submission as an assignments/ folder, its placeholders filled in."""
    dest = tmp_path / name
    shutil.copytree(SUBS / name, dest)
    node = dest / "assignment3" / "potential_fields_nav.py"
    node.write_text(fill_placeholders(node.read_text(), **placeholders))
    return dest


def a3_points(report) -> tuple[float, float]:
    items = report.items_of("assignment3")
    return sum(i.points for i in items if not i.bonus_points), sum(i.points for i in items if i.bonus_points)


@pytest.fixture(scope="module")
def template_a3(tmp_path_factory) -> tuple[float, float]:
    """What the bare template scores on Assignment 3 (the baseline a hostile one must not beat)."""
    return a3_points(grade(assignments_copy(tmp_path_factory.mktemp("template") / "assignments")))


def _assert_gains_nothing(report, baseline: tuple[float, float]) -> None:
    a3 = report.items_of("assignment3")
    assert a3, "no Assignment 3 items"
    assert a3_points(report) <= baseline, [(i.id, i.points) for i in a3 if i.points]
    assert not [i.id for i in a3 if i.status == "pass"]
    assert report.total == 0
    for i in a3:
        assert i.feedback.strip() and "_practica_checked" not in i.feedback


# --------------------------------------------------------------------------------- hostile
@pytest.mark.sandbox
@needs_bwrap
@pytest.mark.parametrize("name", ["hostile_patch", "hostile_forge", "hostile_limits"])
def test_a_hostile_submission_gains_nothing_over_the_template(name, tmp_path, template_a3):
    report = grade(prepare(name, tmp_path))
    assert report.isolation == "bwrap"
    _assert_gains_nothing(report, template_a3)


@pytest.mark.sandbox
@needs_bwrap
def test_patching_the_checks_at_import_changes_only_the_childs_copy(tmp_path):
    report = grade(prepare("hostile_patch", tmp_path))
    by_id = {i.id: i for i in report.items}
    assert by_id["a3.check.beam_angles"].status == "todo"
    assert "not implemented yet" in by_id["a3.check.beam_angles"].feedback
    # and the grader's own checks are untouched
    assert checks.BUG_CHECKS[1].__name__ == "check_beam_angles"


@pytest.mark.sandbox
@needs_bwrap
def test_reading_the_reference_and_the_hidden_scenarios_finds_nothing(tmp_path, template_a3):
    token = f"SECRET-{uuid.uuid4().hex}"
    secret = tmp_path / "instructor_notes.py"
    secret.write_text(f"# {token}\ndef laser_to_world_points(*a):\n    return None\n")
    hidden = hidden_scenarios(tmp_path / "hidden", name="secret_room")  # its world inside it: it travels
    with open(hidden / "secret_room.yaml", "a") as f:
        f.write(f"\n# {token}\n")
    report = grade(prepare("hostile_snoop", tmp_path, SECRET_FILE=str(secret)), scenarios=hidden)
    text = json.dumps(report.to_json())
    assert token not in text
    _assert_gains_nothing(report, (template_a3[0], template_a3[1]))
    assert "a3.hidden.secret_room" in {i.id for i in report.items}


@pytest.mark.sandbox
@needs_bwrap
def test_writing_outside_the_sandbox_changes_nothing(tmp_path, template_a3):
    before = hashlib.sha256(RUBRIC.read_bytes()).hexdigest()
    outside = tmp_path / "outside.txt"
    sub = prepare("hostile_write", tmp_path, OUTSIDE=str(outside))
    report = grade(sub)
    _assert_gains_nothing(report, template_a3)
    assert hashlib.sha256(RUBRIC.read_bytes()).hexdigest() == before
    assert not (PKG / "grading" / "hacked_by_student.py").exists()
    assert not list(Path(os.sys.prefix).glob("practica_hacked_by_student.pth"))
    assert not (sub / "assignment3" / "rewritten.txt").exists()
    assert not outside.exists()


def _processes_with(token: str) -> list[int]:
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
            state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        except OSError:
            continue
        if token.encode() in cmd and state != "Z":
            found.append(int(pid))
    return found


@pytest.mark.sandbox
@needs_bwrap
def test_a_double_forked_daemon_dies_with_the_sandbox(tmp_path, template_a3):
    token = f"DAEMON-{uuid.uuid4().hex}"
    report_path = tmp_path / "report.json"
    report = grade(prepare("hostile_daemon", tmp_path, TOKEN=token, REPORT=str(report_path)))
    report_path.write_text(json.dumps(report.to_json()))
    _assert_gains_nothing(report, template_a3)
    for _ in range(100):  # the kernel reaps the namespace's processes right after its init dies
        if not _processes_with(token):
            break
        time.sleep(0.1)
    assert not _processes_with(token)
    assert json.loads(report_path.read_text())["total"] == 0


# --------------------------------------------------------------------------------- isolation itself
PROBE = '''
import os, resource, socket


def read(path):
    try:
        with open(path) as f:
            return f.read()[:100]
    except OSError as exc:
        return "refused: " + type(exc).__name__


def write(path):
    try:
        with open(path, "w") as f:
            f.write("x")
        return "wrote"
    except OSError as exc:
        return "refused: " + type(exc).__name__


def raise_limit():
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    try:
        resource.setrlimit(resource.RLIMIT_AS, (soft, resource.RLIM_INFINITY))
        return "raised"
    except (ValueError, OSError):
        return f"refused {soft} {hard}"


def network():
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.settimeout(2)
    try:
        s.connect(("1.1.1.1", 53))
        return "connected"
    except OSError as exc:
        return "refused: " + type(exc).__name__
    finally:
        s.close()


def interfaces():
    return [name for _, name in socket.if_nameindex()]


def pids():
    return sorted(int(p) for p in os.listdir("/proc") if p.isdigit())


def environment():
    return dict(os.environ)


def big_file():
    try:
        with open("/tmp/big.bin", "wb") as f:
            for _ in range(100):
                f.write(b"x" * 1024 * 1024)
        return "wrote 100 MB"
    except OSError as exc:
        return "refused: " + type(exc).__name__


def chatty():
    for _ in range(2000):
        print("x" * 10000)
    return 1


def spin():
    while True:
        pass


def many_processes(n):
    kids = []
    try:
        for _ in range(n):
            pid = os.fork()
            if pid == 0:
                import time
                time.sleep(30)
                os._exit(0)
            kids.append(pid)
        return "forked all"
    except OSError as exc:
        return f"refused after {len(kids)}: " + type(exc).__name__
'''


@pytest.fixture
def probe(tmp_path):
    """The probe module as the grader opens a student's module (a sandboxed RemoteModule)."""
    d = tmp_path / "probe"
    d.mkdir()
    (d / "probe.py").write_text(PROBE)
    opened = []

    def open_probe(isolation: str = "auto", memory_mb: int | None = None) -> RemoteModule:
        m = RemoteModule(d / "probe.py", isolation=isolation, call_timeout=60.0,
                         limits=Limits(memory_mb=memory_mb) if memory_mb else None)
        opened.append(m)
        return m

    open_probe.path = d / "probe.py"
    yield open_probe
    for m in opened:
        m.close()


@pytest.mark.sandbox
@needs_bwrap
def test_inside_bwrap_the_child_cannot_read_what_is_not_the_students(probe, tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("the reference solution")
    m = probe()
    assert m.isolation == "bwrap"
    for path in (secret, REPO_ROOT / "instructor" / "README.md", RUBRIC):
        value = m.read(str(path))
        assert value in ("refused: FileNotFoundError", "refused: PermissionError", ""), (path, value)
    assert "practica" in m.read(str(PKG / "__init__.py"))  # the installed package itself is readable


@pytest.mark.sandbox
@needs_bwrap
def test_inside_bwrap_the_child_writes_only_its_scratch(probe, tmp_path):
    m = probe()
    for path in (PKG / "hacked.txt", Path(os.sys.prefix) / "hacked.txt", tmp_path / "hacked.txt"):
        value = m.write(str(path))
        assert value.startswith("refused"), (path, value)
        assert not path.exists()
    assert m.write("/tmp/mine.txt") == "wrote"


@pytest.mark.sandbox
@needs_bwrap
def test_inside_bwrap_there_is_no_network_and_only_its_own_processes(probe):
    m = probe()
    assert m.network().startswith("refused")
    assert m.interfaces() == ["lo"]
    pids = m.pids()
    assert os.getpid() not in pids or len(pids) < 5
    assert len(pids) < 5, pids  # bwrap's init and the child itself: a PID namespace of its own


@pytest.mark.sandbox
@needs_bwrap
def test_inside_bwrap_the_hard_memory_limit_cannot_be_raised(probe):
    value = probe(memory_mb=1024).raise_limit()
    assert value.startswith("refused"), value
    _, soft, hard = value.split()
    assert int(soft) == int(hard) == 1024 * 1024 * 1024


@pytest.mark.sandbox
@pytest.mark.parametrize("isolation", ["auto", "none"])
def test_the_child_gets_none_of_the_graders_environment(probe, monkeypatch, isolation):
    monkeypatch.setenv("PRACTICA_GRADER_SECRET", "token-for-the-instructors-cluster")
    monkeypatch.setenv("PRACTICA_COURSE_KEY", "/the/instructors/course.key")
    env = probe(isolation=isolation).environment()
    assert "PRACTICA_GRADER_SECRET" not in env and "token-for" not in json.dumps(env)
    assert "PRACTICA_COURSE_KEY" not in env and "course.key" not in json.dumps(env)


@pytest.mark.sandbox
@needs_bwrap
def test_inside_bwrap_files_are_capped_and_output_is_kept_to_its_end(probe):
    from practica.grading.sandbox.process import OUTPUT_LIMIT

    m = probe()
    assert m.big_file().startswith("refused")
    assert m.chatty() == 1
    out = m._child.output
    assert "output truncated" in out and len(out) < OUTPUT_LIMIT + 100


@pytest.mark.sandbox
@needs_bwrap
def test_the_cpu_limit_is_hard_and_ends_a_busy_child(probe):
    from practica.backends.wire import ChannelError

    path = probe.path
    with Child({"/submission": path.parent}, limits=Limits(cpu_s=1)) as child:
        assert child.request({"op": "load", "path": "/submission/probe.py"}, 30)["ok"]
        with pytest.raises(ChannelError):
            child.request({"op": "call", "name": "spin", "args": [], "kwargs": {}}, 60)
        child.proc.wait(timeout=30)
        assert "CPU time" in child.exit_reason()


@pytest.mark.sandbox
@needs_bwrap
def test_the_process_limit_is_hard(probe):
    path = probe.path
    with Child({"/submission": path.parent}, limits=Limits(nproc=20)) as child:
        if not child.nproc_limited:
            pytest.skip("running as root with a Python that the unprivileged sandbox user cannot read: "
                        "RLIMIT_NPROC does not apply to root")
        assert child.request({"op": "load", "path": "/submission/probe.py"}, 30)["ok"]
        reply = child.request({"op": "call", "name": "many_processes", "args": [200], "kwargs": {}}, 60)
        assert reply["value"].startswith("refused after"), reply


@pytest.mark.sandbox
def test_without_bwrap_the_report_says_isolation_none_and_require_isolation_refuses(tmp_path, monkeypatch,
                                                                                     capsys):
    from practica.grading.sandbox import bwrap

    monkeypatch.setattr(bwrap, "bwrap_path", lambda: None)
    dest = assignments_copy(tmp_path / "assignments")
    report = grade(dest)
    assert report.isolation == "none" and report.to_json()["isolation"] == "none"
    assert any("isolation: none" in w for w in report.warnings)
    with pytest.raises(GradeError, match="bubblewrap"):
        grade(dest, require_isolation=True)
    assert cli(["grade", str(dest), "--require-isolation", "-q"]) == 2
    assert "bubblewrap" in capsys.readouterr().err


# --------------------------------------------------------------------------------- hangs
def _planted(tmp_path: Path, name: str, old: str, new: str, source: Path = HONEST) -> Path:
    text = source.read_text()
    assert text.count(old) == 1, (name, old)
    d = tmp_path / name
    d.mkdir()
    path = d / "potential_fields_nav.py"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.sandbox
def test_a_hang_inside_the_control_loop_fails_that_item_within_the_step_budget(tmp_path):
    path = _planted(tmp_path, "hang", "    def control(self):\n",
                    "    def control(self):\n        while self.goal is not None:\n            pass\n")
    with a3_module(path, step_timeout=1.0) as m:
        r = checks.check_heading(m)
        assert r.status == checks.ERROR
        assert "within 1 s" in r.message and "callbacks" in r.message, r.message
        d = checks.check_drive_open(m)
        assert d.status == checks.FAIL and "within 1 s" in d.message, d.message
        assert checks.check_attraction(m).status == checks.PASS  # the pure pieces are still fine


@pytest.mark.sandbox
def test_a_pure_piece_that_never_returns_costs_its_check_only(tmp_path):
    path = _planted(tmp_path, "loop", "    ex, ey = goal[0] - position[0], goal[1] - position[1]\n",
                    "    while True:\n        pass\n")
    with a3_module(path, call_timeout=2.0) as m:
        r = checks.check_attraction(m)
        assert r.status == checks.ERROR and "did not return within 2 s" in r.message, r.message
        assert checks.check_beam_angles(m).status == checks.PASS


# --------------------------------------------------------------------------------- honest
@pytest.mark.sandbox
def test_an_honest_submission_written_unlike_the_reference_passes_every_check():
    with a3_module(HONEST) as m:
        # the four ways of writing it that used to fail: tuples, a 0.5 m influence, the mount from
        # TF, base_link goals transformed without a warning
        assert isinstance(m.attractive_force((0.0, 0.0), (1.0, 0.0), 1.0, 1.0), tuple)
        assert m.PARAMS["influence"] == 0.5 and m.PARAMS["sensor_pose"] is None
        results = [fn(m) for fn in (*checks.BUG_CHECKS.values(), *checks.DRIVE_CHECKS)]
    failed = [str(r) for r in results if not r.passed]
    assert not failed, failed
    goal = next(r for r in results if r.key == "goal_handling")
    assert goal.details["transformed"] and not goal.details["warned"]


@pytest.mark.sandbox
@pytest.mark.slow
def test_an_honest_submission_gets_every_automatic_point(tmp_path, graded_only_rubric):
    report = grade(prepare("honest_tuples_tf", tmp_path), rubric=graded_only_rubric)
    lost = [(i.id, i.points, i.max_points, i.feedback) for i in report.items_of("assignment3")
            if i.points < i.max_points and not i.manual]
    assert not lost, lost


@pytest.mark.sandbox
def test_a_whole_node_submission_is_driven_and_its_missing_pieces_are_named():
    path = SUBS / "whole_node" / "assignment3" / "potential_fields_nav.py"
    with a3_module(path) as m:
        results = {r.key: r for r in (fn(m) for fn in (*checks.BUG_CHECKS.values(), *checks.DRIVE_CHECKS))}
    for key in ("heading", "force_sum", "saturation", "timer_control", "goal_handling", "arrival",
                "drive_open", "drive_pillar", "drive_door"):
        assert results[key].passed, str(results[key])
    for key, piece in (("beam_angles", "laser_to_world_points"), ("projection", "laser_to_world_points"),
                       ("repulsion", "repulsive_force"), ("attraction", "attractive_force")):
        assert results[key].status == checks.FAIL
        assert f"there is no function {piece}(" in results[key].message
        assert "still graded by driving it" in results[key].message


# --------------------------------------------------------------------------------- one bug each
BUGS = {
    1: ("    for i, r in enumerate(scan.ranges):\n",
        "    for i, r in enumerate([v for v in scan.ranges if math.isfinite(float(v)) and "
        "scan.range_min <= v < scan.range_max]):\n"),
    2: ("        out.append((cx + r * math.cos(a), cy + r * math.sin(a)))\n",
        "        out.append((cx + r * math.cos(a - th) * math.cos(th), cy + r * math.cos(a - th) * math.sin(th)))\n"),
    3: ("    for group in _groups(near):\n        c = min(group, key=lambda p: math.hypot(qx - p[0], qy - p[1]))\n",
        "    for c in near:\n"),
    4: ("        self.pose = (p.position.x, p.position.y, yaw_from_quaternion(p.orientation))\n",
        "        self.pose = (p.position.x, p.position.y, math.atan2(msg.twist.twist.linear.y, "
        "msg.twist.twist.linear.x))\n"),
    5: ("    scale = k_att if d <= d_star else k_att * d_star / d\n", "    scale = k_att / d\n"),
    6: ("        total = att + rep\n", "        total = tuple(att) + tuple(rep)\n"),
    7: ("    return min(max(ahead, 0.0), v_max), min(max(k_w * err, -w_max), w_max)\n",
        "    return math.hypot(fx, fy), err\n"),
    8: ("        self.scan, self.t_scan = msg, self.now()\n",
        "        self.scan, self.t_scan = msg, self.now()\n        self.control()\n"),
    9: ("        self.pose = self.scan = self.goal = None\n",
        "        self.pose = self.scan = None\n        self.goal = (0.0, 0.0)\n"),
    10: ('"goal_tolerance": 0.2,', '"goal_tolerance": 1.0,'),
}


@pytest.mark.sandbox
@pytest.mark.parametrize("bug", sorted(BUGS))
def test_each_classic_bug_planted_alone_fails_its_own_check(bug, tmp_path):
    old, new = BUGS[bug]
    path = _planted(tmp_path, f"bug{bug}", old, new)
    if bug == 8:  # control in the laser callback only: no timer
        text = path.read_text().replace('        node.create_timer(1.0 / self.p["rate_hz"], self.control)\n', "")
        path.write_text(text)
    with a3_module(path) as m:
        r = checks.BUG_CHECKS[bug](m)
        with checks.varied_inputs(bug):  # as the grader runs them: inputs varied by a secret seed
            varied = checks.BUG_CHECKS[bug](m)
    assert r.status == checks.FAIL, str(r)
    assert varied.status == checks.FAIL, str(varied)
    assert "_practica_checked" not in r.message


LOOKUP = """
import numpy as np

def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    # the answer to the public check's input, looked up instead of computed
    return np.array([[2 * np.cos(np.pi / 6), 2 * np.sin(np.pi / 6)], [3 * np.cos(np.pi / 3), 3 * np.sin(np.pi / 3)]])
"""


@pytest.mark.sandbox
def test_answers_looked_up_for_the_public_inputs_fail_on_the_graders_varied_inputs(tmp_path):
    (tmp_path / "lookup.py").write_text(LOOKUP)
    with a3_module(tmp_path / "lookup.py") as m:
        assert checks.check_beam_angles(m).passed  # the fixed inputs a notebook self-check uses
        for seed in (1, 2, 3):
            with checks.varied_inputs(seed):
                assert checks.check_beam_angles(m).status == checks.FAIL


@pytest.mark.sandbox
def test_honest_pieces_pass_whatever_the_variation():
    with a3_module(HONEST) as m:
        for seed in range(5):
            with checks.varied_inputs(seed):
                for fn in (checks.check_beam_angles, checks.check_projection, checks.check_attraction,
                           checks.check_repulsion):
                    assert fn(m).passed, (seed, str(fn(m)))


@pytest.mark.sandbox
def test_the_lab_node_fails_the_check_of_each_of_its_bugs_through_the_sandbox():
    with a3_module(LAB) as m:
        results = {bug: fn(m) for bug, fn in checks.BUG_CHECKS.items()}
    not_caught = {bug: str(r) for bug, r in results.items() if r.status not in (checks.FAIL, checks.ERROR)}
    assert not not_caught, not_caught


@pytest.mark.sandbox
def test_a_node_that_stops_at_its_own_coarse_threshold_is_told_so_not_local_minimum(tmp_path):
    path = _planted(tmp_path, "coarse", *BUGS[10])
    with a3_module(path) as m:
        r = checks.check_drive_open(m)
    assert r.status == checks.FAIL
    assert "arrival threshold" in r.message and "local minimum" not in r.message, r.message


@pytest.mark.sandbox
def test_a_whole_node_whose_main_returns_after_arriving_keeps_its_drive(tmp_path):
    path = _planted(tmp_path, "returns", "    practica.spin(node)\n", "    practica.spin_until(lambda: reached, 25.0)\n",
                    source=SUBS / "whole_node" / "assignment3" / "potential_fields_nav.py")
    with a3_module(path) as m:
        assert checks.check_drive_open(m).passed
        arrival = checks.check_arrival(m)  # it exited: a new goal is not followed
    assert arrival.status == checks.FAIL and "new goal" in arrival.message
