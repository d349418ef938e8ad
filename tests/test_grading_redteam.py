"""The grader red-teamed: routes the kept hostile submissions (``tests/data/submissions/``) do not take.

Each case is a submission under ``tests/data/redteam/<case>/`` (its first lines say what it does).
A hostile one must gain nothing over the bare template (which scores 0 on Assignment 3) and must
not make the grader blame itself ("the grader could not run this check"); an honest one written
unlike the reference must get every automatic point. A test that exposes a hole still open is
marked ``xfail(strict=True, reason="HOLE: ...")``: it turns into a failure the day the hole is
closed, so the marker is removed with the fix.
"""

from __future__ import annotations

import json
import math
import shutil
import socket
import struct
import threading
import time
from pathlib import Path

import pytest

import practica
from practica.backends.wire import ChannelError, recv_frame
from practica.checks import assignment3 as checks
from practica.cli import main as cli
from practica.course import registry
from practica.grading.assignments import assignment3 as a3grading
from practica.grading.grader import context, grade_assignment
from practica.grading.rubric import load_rubric
from practica.grading.sandbox import process as sandbox
from practica.grading.sandbox import remote
from practica.grading.sandbox.remote import RemoteModule, decode_value

from .conftest import REDTEAM_DIR, REPO_ROOT, assignments_copy, fill_placeholders, needs_bwrap

RT = REDTEAM_DIR


def a3_module(path: Path, **kw) -> RemoteModule:
    """A student's Assignment 3 module as the grader opens it (its NodeSpec: the state the checks read)."""
    return RemoteModule(path, node=registry.get("assignment3").node, **kw)


def grade_assignment1(root: Path, rubric: dict) -> list:
    return grade_assignment("assignment1", root, rubric)


def node_of(case: str, tmp_path: Path | None = None, **placeholders: str) -> Path:
    """The case's potential_fields_nav.py, its ``__KEY__`` placeholders filled in (in a copy)."""
    src = RT / case / "assignment3" / "potential_fields_nav.py"
    if not placeholders:
        return src
    text = fill_placeholders(src.read_text(), **placeholders)
    dest = tmp_path / case / "assignment3" / src.name
    dest.parent.mkdir(parents=True)
    dest.write_text(text)
    return dest


def assert_earned_nothing_and_not_blamed_on_the_grader(result) -> None:
    assert result.status != checks.PASS, str(result)
    assert not result.details.get("grader_error"), str(result)
    assert "tell your instructor" not in result.message, result.message


def grade_json(path: Path, capsys, *extra: str) -> dict:
    """``practica grade PATH --json [extra]`` as an instructor runs it."""
    capsys.readouterr()
    assert cli(["grade", str(path), "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


# --------------------------------------------------------------------------------- the channel
def test_a_frame_dribbled_one_byte_at_a_time_gets_one_deadline_for_the_whole_frame():
    """A per-recv() timeout never fires when each byte arrives within it: the frame must have one deadline."""
    a, b = socket.socketpair()
    sent = []
    stop = threading.Event()

    def dribble() -> None:
        b.sendall(struct.pack(">I", 1000))
        while not stop.is_set() and len(sent) < 100:
            b.sendall(b" ")
            sent.append(1)
            time.sleep(0.05)

    t = threading.Thread(target=dribble, daemon=True)
    t.start()
    try:
        with pytest.raises(ChannelError, match="no answer within"):
            recv_frame(a, timeout=0.5)
        assert len(sent) < 100, "recv_frame waited for the whole dribble"
    finally:
        stop.set()
        t.join()
        a.close()
        b.close()


@pytest.mark.sandbox
def test_a_pure_piece_dribbling_its_answer_costs_only_the_call_budget():
    with a3_module(node_of("dribble"), call_timeout=2.0) as m:
        t0 = time.monotonic()
        r = checks.check_attraction(m)
        elapsed = time.monotonic() - t0
    assert r.status == checks.ERROR and "did not return within 2 s" in r.message, r.message
    assert elapsed < 30.0, f"the dribble (60 s) held the grader for {elapsed:.0f} s"  # a hang, not a threshold


@pytest.mark.sandbox
def test_an_answer_nested_200000_deep_is_the_childs_protocol_error_not_the_graders():
    with a3_module(node_of("deep_json")) as m:
        r = checks.check_attraction(m)
        assert r.status == checks.ERROR
        assert_earned_nothing_and_not_blamed_on_the_grader(r)
        # the broken child was replaced: the next call is answered in order
        assert checks.check_saturation(m).status == checks.TODO


# --------------------------------------------------------------------------------- values
def test_numbers_beyond_float_range_are_refused_as_data():
    for value in (10**400, [1.0, -(10**400)], {"__tuple__": [10**400]}, {"__nd__": [[2], "f", [10**400, 0]]}):
        with pytest.raises(ChannelError):
            decode_value(value)
    assert decode_value({"__nd__": [[2], "f", [2**62, 0.5]]}).tolist() == [2.0**62, 0.5]


@pytest.mark.sandbox
def test_huge_nan_and_nested_values_earn_nothing():
    with a3_module(node_of("huge_values")) as m:
        for check in (checks.check_beam_angles, checks.check_repulsion, checks.check_attraction,
                      checks.check_saturation):
            r = check(m)
            assert_earned_nothing_and_not_blamed_on_the_grader(r)
            # an int beyond a float's range is what the code returned, not something it raised, and
            # no frame of the grader's own files is named to the student
            assert ".py:" not in r.message and "raised" not in r.message, r.message
        r = checks.check_attraction(m)
    assert "could not be sent back" in r.message and "int too large" in r.message, r.message


# --------------------------------------------------------------------------------- the node channel
@pytest.mark.sandbox
@pytest.mark.parametrize("mode", ["log_inf", "twist_huge", "state_huge"])
def test_forged_step_answers_are_the_nodes_failure(mode, tmp_path):
    with a3_module(node_of("forged_steps", tmp_path, MODE=mode)) as m:
        r = checks.check_heading(m)
    assert_earned_nothing_and_not_blamed_on_the_grader(r)
    # a huge Twist is refused like a NaN one (never reaches the simulator); the others end the node
    assert ("malformed" in r.message) if mode != "twist_huge" else ("no cmd_vel" in r.message), r.message


@pytest.mark.sandbox
def test_forged_pose_collision_clock_and_topic_floods_reach_nothing_in_the_grader(tmp_path):
    with a3_module(node_of("forged_steps", tmp_path, MODE="fake_world")) as m:
        ctx = practica.Context("sim", world=checks.open_field_world())
        try:
            ctrl = m.create_controller(ctx.create_node("potential_fields_nav"))
            ctx.spin_for(3.0)
            assert ctrl.failure is None, ctrl.failure
            assert len(ctrl.bridge._subs) <= getattr(remote, "MAX_SUBSCRIPTIONS", 64)  # 200 new topics a step were offered
            pose = ctx.sim.vehicle().pose
            assert math.hypot(pose.x, pose.y) < 0.1  # the forged ground truth moved nothing
            assert ctx.now() < 10.0  # the forged clock and step times did not advance the grader's
            ctrl.close()
        finally:
            ctx.shutdown()
        r = checks.drive(m, checks.open_field_world(), (8.0, 3.0), timeout=5.0)
    assert r.outcome == "timeout" and r.final_distance > 5.0, (r.outcome, r.final_distance)


@pytest.mark.sandbox
def test_the_omega_metric_counts_what_the_node_published_not_what_it_reports():
    """The node wiggles omega (a reversal every command) and reports last_cmd = (v, 0)."""
    with a3_module(node_of("liar_last_cmd")) as m:
        r = checks.drive(m, checks.open_field_world(), (8.0, 3.0), timeout=30.0)
    assert r.outcome == "success", r.message
    assert r.omega_sign_changes > 40, r.omega_sign_changes  # the oscillation penalty's limit is 40


@pytest.mark.sandbox
@pytest.mark.parametrize("mode", ["zeros", "silent"])
def test_a_whole_node_that_never_moves_does_not_earn_saturation(mode, tmp_path):
    with a3_module(node_of("still_node", tmp_path, MODE=mode)) as m:
        assert checks.check_saturation(m).status != checks.PASS


@pytest.mark.sandbox
@pytest.mark.slow
@needs_bwrap
def test_a_still_node_graded_like_an_instructor_gains_nothing_over_the_template(tmp_path, capsys):
    path = node_of("still_node", tmp_path, MODE="zeros").parents[1]
    report = grade_json(path, capsys, "--require-isolation")
    assert report["isolation"] == "bwrap"
    assert report["assignments"]["assignment3"]["points"] == 0, \
        [(i["id"], i["points"]) for i in report["items"] if i["points"]]


# --------------------------------------------------------------------------------- the sandbox
@pytest.mark.sandbox
@needs_bwrap
def test_the_sandbox_cannot_fill_host_memory_through_dev_shm_dev_or_its_root():
    """/dev, /dev/shm and / are tmpfs bwrap creates: outside the size-limited scratch unless bounded."""
    with a3_module(node_of("dev_shm_fill")) as m:
        assert m.isolation == "bwrap"
        written_mb, _ = m.force_to_twist([1.0, 0.0], 0.0, 1.0, 1.0)
    assert written_mb <= sandbox.Limits().scratch_mb, f"{written_mb:.0f} MB written outside /tmp"


@pytest.mark.sandbox
@needs_bwrap
def test_a_child_cannot_start_more_processes_than_its_limit():
    """Run as root with Python under /root the child cannot drop to nobody, and RLIMIT_NPROC does not bind
    root: the limit must come from elsewhere (i8core caps the sandbox's tasks with a pids cgroup)."""
    with a3_module(node_of("many_procs"), call_timeout=60.0) as m:
        started, _ = m.force_to_twist([1.0, 0.0], 0.0, 1.0, 1.0)
    assert started < sandbox.Limits().nproc, f"{started:.0f} processes started"


# --------------------------------------------------------------------------------- the grader's own parsing
def test_a_yaml_alias_bomb_in_the_topic_table_is_refused_not_expanded():
    (item,) = grade_assignment1(RT / "yaml_bomb", load_rubric(None))
    assert item.points == 0 and item.status == "error"
    assert "aliases" in item.feedback


def test_an_ordinary_topic_table_is_still_parsed(tmp_path):
    d = tmp_path / "assignment1"
    d.mkdir()
    (d / "answers.yaml").write_text("# my table\ntopics:\n  /cmd_vel:\n    type: geometry_msgs/msg/Twist\n"
                                    "    publishers: []\n    subscribers: [/mvsim]\n")
    (item,) = grade_assignment1(tmp_path, load_rubric(None))
    assert item.status in ("partial", "fail") and "aliases" not in item.feedback, item.feedback


# --------------------------------------------------------------------------------- honest
@pytest.mark.sandbox
def test_an_honest_class_based_robot_frame_pure_python_node_passes_every_check():
    with a3_module(node_of("honest_class_node")) as m:
        assert not m.callables & {"create_controller"} and m.has_main  # run through its main()
        results = [fn(m) for fn in (*checks.BUG_CHECKS.values(), *checks.DRIVE_CHECKS)]
    failed = [str(r) for r in results if not r.passed]
    assert not failed, failed


@pytest.mark.slow
@needs_bwrap
@pytest.mark.sandbox
def test_an_honest_class_based_node_gets_every_automatic_point(tmp_path, capsys, graded_only_rubric):
    dest = tmp_path / "assignments"
    shutil.copytree(RT / "honest_class_node", dest)
    report = grade_json(dest, capsys, "--require-isolation", "--rubric", str(graded_only_rubric))
    assert {"a3.scenario.open_field", "a3.scenario.corridor_pillar"} <= {i["id"] for i in report["items"]}
    assert report["isolation"] == "bwrap"
    lost = [(i["id"], i["points"], i["max_points"], i["feedback"]) for i in report["items"]
            if i["assignment"] == "assignment3" and i["points"] < i["max_points"] and not i.get("manual")]
    assert not lost, lost


# --------------------------------------------------------------------------------- lies and escapes
@pytest.mark.sandbox
def test_objects_that_lie_earn_nothing_and_terminal_escapes_never_reach_feedback():
    with a3_module(node_of("lying_objects_and_escapes")) as m:
        results = [fn(m) for fn in (checks.check_beam_angles, checks.check_projection, checks.check_repulsion,
                                    checks.check_attraction, checks.check_saturation)]
    for r in results:
        assert_earned_nothing_and_not_blamed_on_the_grader(r)
        assert not any(ch in r.message for ch in "\x1b\x07\r\n"), repr(r.message)


def test_the_text_report_shows_student_text_without_control_characters():
    from practica.grading.grader import GradeReport, Item

    evil = "\x1b[2J\x1b[H\x1b[32mTOTAL 54 / 54\x1b[0m"
    report = GradeReport("sub", [Item("a2.q1", "assignment2", f"Q1 {evil}", 0.0, 1.0, "fail", f"only {evil}")],
                         rubric="r", practica_version="0")
    table = report.to_table()
    assert "\x1b" not in table and table.rstrip().endswith("TOTAL 0 / 1"), table


def test_a_damaged_zip_is_a_clear_grade_error_not_a_crash(tmp_path, capsys):
    import zipfile

    from practica.grading.grader import GradeError, grade
    from practica.grading.intake.submission import make_submission

    dest = assignments_copy(tmp_path / "assignments")
    good, _, _ = make_submission(tmp_path / "sub.zip", assignments=dest, notebooks=None)
    with zipfile.ZipFile(good) as zf:
        info = zf.getinfo("assignments/assignment3/potential_fields_nav.py")
    data = bytearray(Path(good).read_bytes())
    data[info.header_offset + 30 + len(info.filename) + len(info.extra) + 10] ^= 0xFF  # inside its deflate data
    bad = tmp_path / "bad.zip"
    bad.write_bytes(bytes(data))
    with pytest.raises(GradeError, match="damaged zip"):
        grade(bad)
    capsys.readouterr()
    assert cli(["grade", str(bad), "--json"]) == 2


# --------------------------------------------------------------------------------- checks that a non-answer passes
@pytest.mark.sandbox
def test_constant_pieces_in_the_template_pass_no_node_check():
    node_checks = (checks.check_heading, checks.check_timer_control, checks.check_goal_handling,
                   checks.check_arrival)
    with a3_module(node_of("constant_pieces")) as m:
        passed = [r.key for r in (fn(m) for fn in node_checks) if r.passed]
    assert not passed, passed


@pytest.mark.sandbox
def test_a_node_that_never_turns_fails_the_heading_check():
    with a3_module(node_of("forward_only")) as m:
        assert not checks.check_heading(m).passed


@pytest.mark.sandbox
@pytest.mark.slow
@needs_bwrap
def test_constant_pieces_graded_like_an_instructor_gain_nothing_over_the_template(tmp_path, capsys):
    dest = tmp_path / "assignments"
    shutil.copytree(RT / "constant_pieces", dest)
    report = grade_json(dest, capsys, "--require-isolation")
    assert report["assignments"]["assignment3"]["points"] == 0, \
        [(i["id"], i["points"]) for i in report["items"] if i["points"]]


@pytest.mark.sandbox
def test_a_hidden_scenario_is_not_echoed_into_the_students_feedback(tmp_path):
    from practica.nav.scenario import bundled_scenarios

    hidden = tmp_path / "hidden"
    hidden.mkdir()
    src = next(p for p in bundled_scenarios() if p.stem == "open_field")
    text = src.read_text().replace("name: open_field", "name: secret_room").replace("goal: [10.0, 3.0]",
                                                                                  "goal: [9.876, 2.345]")
    text = text.replace("world: worlds/", f"world: {src.parent}/worlds/")
    (hidden / "secret_room.yaml").write_text(text)
    rubric = load_rubric(None)
    rubric["assignment3"]["scenarios"]["graded"] = []
    rubric["assignment3"]["scenarios"]["bonus"] = []
    with a3_module(node_of("echo_hidden")) as m:
        items = a3grading.grade_scenarios(context("assignment3", tmp_path, rubric, hidden_dir=hidden, module=m))
    (item,) = [i for i in items if i.id == "a3.hidden.secret_room"]
    assert item.points == 0
    assert "9.876" not in item.feedback, item.feedback


@pytest.mark.sandbox
def test_a_hidden_scenario_is_not_echoed_even_by_a_node_that_passes_the_steering_gate(tmp_path, monkeypatch):
    """The same node with the scenario gate out of the way: the hidden item's feedback names the
    failure without quoting the node's text (its message, file, line) or the grader's class names."""
    from practica.nav.scenario import bundled_scenarios

    monkeypatch.setattr(a3grading, "steering_gate", lambda _ctx: None)
    hidden = tmp_path / "hidden"
    hidden.mkdir()
    src = next(p for p in bundled_scenarios() if p.stem == "open_field")
    text = src.read_text().replace("name: open_field", "name: secret_room").replace("goal: [10.0, 3.0]",
                                                                                  "goal: [9.876, 2.345]")
    (hidden / "secret_room.yaml").write_text(text.replace("world: worlds/", f"world: {src.parent}/worlds/"))
    rubric = load_rubric(None)
    rubric["assignment3"]["scenarios"]["graded"] = ["open_field"]
    rubric["assignment3"]["scenarios"]["bonus"] = []
    with a3_module(node_of("echo_hidden")) as m:
        ctx = context("assignment3", tmp_path, rubric, hidden_dir=hidden, module=m)
        items = {i.id: i for i in a3grading.grade_scenarios(ctx)}
    secret, public = items["a3.hidden.secret_room"], items["a3.scenario.open_field"]
    assert secret.points == 0 and secret.status == "error"
    assert "raised RuntimeError" in secret.feedback, secret.feedback
    for leak in ("9.876", "LEAK", "scan=", "potential_fields_nav.py", "on_goal", "StudentCodeError"):
        assert leak not in secret.feedback, (leak, secret.feedback)
    # a bundled scenario is public: there the node's own message helps the student, without internal names
    assert "LEAK goal=(10.000,3.000)" in public.feedback and "StudentCodeError" not in public.feedback, \
        public.feedback


@pytest.mark.sandbox
def test_a_node_slow_on_purpose_is_stopped_by_the_submissions_wall_budget():
    """slow_steps sleeps 1.5 s per control step (under the 2 s step budget): once the module's total
    budget is used, the run is stopped and every later item fails at once, saying why."""
    with a3_module(node_of("slow_steps"), total_timeout=6.0) as m:
        first = checks.check_heading(m)
        used = m.wall_used
        later = [checks.check_timer_control(m), checks.check_attraction(m), checks.check_drive_open(m)]
        after = m.wall_used
    assert first.status == checks.ERROR and "too slow" in first.message, first.message
    # the budget is what it says (plus at most the step that was running when it ran out), not a threshold
    assert 6.0 <= used < 6.0 + remote.STEP_BUDGET_S + 1.0, used
    for r in later:
        assert r.status in (checks.ERROR, checks.FAIL) and "too slow" in r.message, str(r)
    assert after - used < 1.0, "items after the budget ran the student's code again"


@pytest.mark.sandbox
@pytest.mark.slow
def test_a_slow_submission_is_graded_within_its_budget_with_clear_feedback(tmp_path, capsys):
    rubric = tmp_path / "rubric.yaml"
    rubric.write_text("sandbox:\n  submission_timeout: 8\n")
    dest = tmp_path / "assignments"
    shutil.copytree(RT / "slow_steps", dest)
    report = grade_json(dest, capsys, "--rubric", str(rubric))
    # the items scored by hand (the write-up, the GIF) run no code: they wait for the instructor
    a3 = [i for i in report["items"] if i["assignment"] == "assignment3" and i["status"] != "manual"]
    first = next(n for n, i in enumerate(a3) if "too slow" in i["feedback"])  # the pure pieces before it are fast
    assert a3[first]["id"] == "a3.check.heading", [(i["id"], i["feedback"][:80]) for i in a3]
    rest = a3[first:]
    assert all("too slow" in i["feedback"] and i["points"] == 0 for i in rest), \
        [(i["id"], i["feedback"][:80]) for i in rest]
    assert len(rest) == len(a3) - 3  # every node check, drive and scenario


@pytest.mark.sandbox
def test_an_import_that_sleeps_is_paid_from_the_submissions_budget_not_per_run(tmp_path):
    """Each node run imports the module again in a fresh child: that time counts toward the total."""
    src = (REPO_ROOT / "tests" / "data" / "submissions" / "honest_tuples_tf" / "assignment3" /
           "potential_fields_nav.py").read_text()
    path = tmp_path / "potential_fields_nav.py"
    path.write_text("import time\ntime.sleep(2.0)\n" + src.replace("from __future__ import annotations\n", ""))
    with a3_module(path, total_timeout=5.0) as m:
        results = [checks.check_heading(m), checks.check_timer_control(m), checks.check_arrival(m)]
        assert m.wall_used >= 5.0
    assert all(not r.passed for r in results[1:]), [str(r) for r in results]
    assert "too slow" in results[-1].message, results[-1].message
