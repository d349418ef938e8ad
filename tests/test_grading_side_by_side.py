"""A grade at the simulator's speed, and the same grade: node runs side by side, the wire's answers.

A submission's scenarios run in grader workers forked from the grading process, side by side
(:mod:`practica.grading.runs`), each with its own control channel to the submission's one
sandbox; the report is the same for any number of them. A worker that dies leaves its run to
the grading process; an interrupted grade leaves no worker behind. Through the sandbox, an
array keeps its kind both ways and a keyword argument arrives decoded, and a node's step
answers carry only what changed (the grader keeps the rest).
"""

from __future__ import annotations

import json
import os
import shutil
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from practica.checks import assignment3 as checks
from practica.course import registry
from practica.grading import runs
from practica.grading.assignments import assignment3 as a3grading
from practica.grading.grader import grade
from practica.grading.sandbox import bridge
from practica.grading.sandbox.reaper import children
from practica.grading.sandbox.remote import RemoteModule

from .conftest import REPO_ROOT

pytestmark = pytest.mark.sandbox

HONEST = REPO_ROOT / "tests" / "data" / "submissions" / "honest_tuples_tf"
#: three scenario runs (two graded, one bonus), no other: enough to put runs side by side
THREE_SCENARIOS = ("assignment3:\n  scenarios:\n    graded: [open_field, door_centred]\n"
                   "    bonus: [goal_near_wall]\n    unlisted: skip\n")


def a3_module(path: Path, **kw) -> RemoteModule:
    return RemoteModule(path, node=registry.get("assignment3").node, **kw)


def _items(report) -> list[tuple]:
    return [(i.id, i.points, i.status, i.feedback, json.dumps(i.details, sort_keys=True),
             json.dumps(i.measure, sort_keys=True)) for i in report.items]


@pytest.mark.slow
def test_scenarios_side_by_side_give_the_report_one_at_a_time_gives(tmp_path, monkeypatch):
    rubric = tmp_path / "rubric.yaml"
    rubric.write_text(THREE_SCENARIOS)
    folder = tmp_path / "assignments"
    shutil.copytree(HONEST, folder)
    where = tmp_path / "pids.txt"
    real = a3grading.run_scenario_remote

    def run_scenario_remote(*a, **kw):  # note where each run happened (a worker writes it from its own process)
        with where.open("a") as f:
            f.write(f"{os.getpid()}\n")
        return real(*a, **kw)

    monkeypatch.setattr(a3grading, "run_scenario_remote", run_scenario_remote)
    key = b"side by side, same grade" * 2
    one = grade(folder, rubric=rubric, course_key=key, jobs=1)
    assert where.read_text().split() == [str(os.getpid())] * 3  # one at a time: here
    where.unlink()
    two = grade(folder, rubric=rubric, course_key=key, jobs=2)
    pids = where.read_text().split()
    # every run in the grade's workers (two of them, with the drives), none here
    assert len(pids) == 3 and str(os.getpid()) not in pids and len(set(pids)) <= 2, pids
    assert _items(one) == _items(two)
    assert one.to_json()["items"] == two.to_json()["items"]
    scenarios = [i for i in two.items if i.id.startswith("a3.scenario.")]
    assert len(scenarios) == 3 and all(i.status == "pass" for i in scenarios), [(i.id, i.feedback) for i in scenarios]


def test_one_at_a_time_the_runs_go_in_a_serial_grades_order(tmp_path):
    """One job (a batch's worker): the checks, the drives, the steering gate, then the scenarios in
    the items' order, graded before bonus, as before runs could go side by side (a submission
    slow on purpose runs out of its wall budget on the same items)."""
    rubric = tmp_path / "rubric.yaml"
    rubric.write_text(THREE_SCENARIOS)
    folder = tmp_path / "assignments"
    shutil.copytree(HONEST, folder)
    lines: list[str] = []
    report = grade(folder, rubric=rubric, course_key=b"in the order of old" * 2, jobs=1, progress=lines.append)
    a3 = [line.removeprefix("assignment 3: ") for line in lines if line.startswith("assignment 3: ")]
    checks_run = [x.removeprefix("check ") for x in a3 if x.startswith("check ")]
    scenarios_run = [x.removeprefix("scenario ") for x in a3 if x.startswith("scenario ")]
    assert checks_run == [c.key for c in a3grading.CHECKS]  # the drives last among the checks, in order
    assert a3.index(f"check {a3grading.CHECKS[-1].key}") < min(a3.index(f"scenario {s}") for s in scenarios_run)
    items = [i.id.removeprefix("a3.scenario.") for i in report.items if i.id.startswith("a3.scenario.")]
    assert sorted(items) == ["door_centred", "goal_near_wall", "open_field"]
    # the items' order, the graded ones before the bonus one (the bonus gate reads them), not the longest first
    assert scenarios_run == [x for x in items if x != "goal_near_wall"] + ["goal_near_wall"]


#: the classic "wrapped the yaw wrong" bug: the projection check (bug 2) fails, and runs go wrong
QUARTER_TURN = ("    x, y, th = robot_pose\n",
                "    x, y, th = robot_pose\n    th = math.fmod(th, math.pi / 2)  # wrong: wraps to a quarter turn\n")


@pytest.mark.slow
def test_a_run_in_a_worker_names_the_bug_check_that_failed_before_it(tmp_path, monkeypatch):
    """The check session (a run that goes wrong names the failed bug check as its cause) reaches
    the workers: they are forked inside it, once the bug checks ran here, so a scenario run in a
    worker says what a serial grade says."""
    rubric = tmp_path / "rubric.yaml"
    rubric.write_text("assignment3:\n  scenarios:\n    graded: [open_field, pillar_gap]\n    unlisted: skip\n")
    node = tmp_path / "assignments" / "assignment3" / "potential_fields_nav.py"
    node.parent.mkdir(parents=True)
    text = (HONEST / "assignment3" / "potential_fields_nav.py").read_text()
    assert text.count(QUARTER_TURN[0]) == 1
    node.write_text(text.replace(*QUARTER_TURN))
    where = tmp_path / "pids.txt"
    real = a3grading.run_scenario_remote

    def run_scenario_remote(*a, **kw):
        with where.open("a") as f:
            f.write(f"{os.getpid()}\n")
        return real(*a, **kw)

    monkeypatch.setattr(a3grading, "run_scenario_remote", run_scenario_remote)
    key = b"a cause found before the run" * 2
    one = grade(node.parents[1], rubric=rubric, course_key=key, jobs=1)
    where.unlink()
    two = grade(node.parents[1], rubric=rubric, course_key=key, jobs=2)
    assert str(os.getpid()) not in where.read_text().split()  # the scenarios ran in workers
    assert one.to_json()["items"] == two.to_json()["items"]
    items = {i.id: i for i in two.items}
    assert items["a3.check.projection"].status == "fail"
    gap = items["a3.scenario.pillar_gap"]
    assert gap.status == "fail" and "bug 2 (projection)" in gap.feedback, gap.feedback


@pytest.mark.slow
def test_bonus_runs_started_while_the_gate_was_open_are_dropped_when_it_closes(tmp_path):
    """A node without repulsion reaches the open field's goal and hits the offset pillar: the bonus
    gate stays shut. Its bonus runs, started on workers that had nothing else to do, are dropped:
    the report is the serial one, and no run or worker is left behind."""
    rubric = tmp_path / "rubric.yaml"
    rubric.write_text("assignment3:\n  scenarios:\n    graded: [open_field, pillar_offset]\n"
                      "    bonus: [goal_near_wall, forest_s1]\n    unlisted: skip\n")
    node = tmp_path / "assignments" / "assignment3" / "potential_fields_nav.py"
    node.parent.mkdir(parents=True)
    text = (HONEST / "assignment3" / "potential_fields_nav.py").read_text()
    assert text.count('"k_rep": 0.25') == 1
    node.write_text(text.replace('"k_rep": 0.25', '"k_rep": 0.0'))
    key = b"the gate closes on them, twice" * 2
    me = os.getpid()
    before = set(children(me))
    one = grade(node.parents[1], rubric=rubric, course_key=key, jobs=1)
    two = grade(node.parents[1], rubric=rubric, course_key=key, jobs=2)
    assert one.to_json()["items"] == two.to_json()["items"]
    items = {i.id: i for i in two.items}
    assert items["a3.scenario.open_field"].status == "pass"
    assert items["a3.scenario.pillar_offset"].status == "fail"
    for bonus in ("a3.scenario.goal_near_wall", "a3.scenario.forest_s1"):
        assert items[bonus].details == {"bonus_gate": False}, items[bonus].feedback
    assert set(children(me)) == before


def test_a_worker_that_dies_leaves_its_run_to_the_grader_and_a_raise_is_reported():
    with a3_module(HONEST / "assignment3" / "potential_fields_nav.py") as m:
        me = os.getpid()
        before = set(children(me))

        def where() -> int:
            return os.getpid()

        def dies_in_a_worker() -> int:
            if os.getpid() != me:
                os._exit(3)
            return -1

        started: list[int] = []
        got = runs.run_side_by_side(m, [where, dies_in_a_worker, where], jobs=2, started=started.append)
        assert got[0] != me and got[2] != me and got[1] == -1  # the dead worker's task ran here
        assert sorted(started) == [0, 1, 1, 2]  # started once in the worker that died, then here

        def raises() -> None:
            raise ValueError("the grader's side failed")

        with pytest.raises(runs.TaskRaised, match="the grader's side failed") as caught:
            runs.run_side_by_side(m, [where, raises], jobs=2)
        assert caught.value.kind == "ValueError"
        assert runs.run_side_by_side(m, [where, where], jobs=1) == [me, me]  # one at a time: here
        assert set(children(me)) == before  # every worker reaped


def test_an_interrupted_grade_leaves_no_worker_behind():
    with a3_module(HONEST / "assignment3" / "potential_fields_nav.py") as m:
        me = os.getpid()
        before = set(children(me))

        def slow() -> int:
            time.sleep(30)
            return os.getpid()

        def started(i: int) -> None:
            if i == 1:
                raise KeyboardInterrupt  # Ctrl-C while the runs go on

        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            runs.run_side_by_side(m, [slow, slow, slow], jobs=2, started=started)
        assert time.monotonic() - t0 < 20, "the workers were waited for instead of stopped"  # a hang, not a threshold
        assert set(children(me)) == before
        assert m.call("attractive_force", (np.zeros(2), np.array([1.0, 0.0]), 1.0, 1.0), {}) is not None  # still usable


def test_runs_stay_in_this_process_where_no_worker_can_be_forked():
    class Plain:  # a module the checks run in-process (no sandbox): nothing to fork workers from
        pass

    assert not runs.can_fork_workers(Plain())
    assert runs.run_side_by_side(Plain(), [os.getpid, os.getpid], jobs=4) == [os.getpid()] * 2


def test_a_pool_runs_in_the_order_submitted_when_alone_and_in_workers_when_not():
    order: list[str] = []

    def task(k: str):
        return lambda: order.append(k) or [k, os.getpid()]

    tasks = {k: task(k) for k in "abcd"}

    class Plain:
        pass

    with runs.Pool(Plain(), tasks, jobs=4) as pool:  # nothing to fork workers from: here
        pool.submit(["b", "a"])
        pool.submit(["c"])
        assert pool.take(["a"]) == {"a": ["a", os.getpid()]}
        assert order == ["b", "a"]  # b first: in the order submitted
        assert pool.take(["c", "b"]) == {"c": ["c", os.getpid()], "b": ["b", os.getpid()]}
        with pytest.raises(KeyError):
            pool.take(["d"])  # never submitted: an error, not a wait forever
    with a3_module(HONEST / "assignment3" / "potential_fields_nav.py") as m, runs.Pool(m, tasks, jobs=2) as pool:
        pool.submit(list("abcd"))
        got = pool.take(list("dcba"))
        assert {k: v[0] for k, v in got.items()} == {k: k for k in "abcd"}
        assert os.getpid() not in {v[1] for v in got.values()}


def test_speculative_runs_start_only_on_idle_workers_and_a_cancelled_one_costs_nothing():
    with a3_module(HONEST / "assignment3" / "potential_fields_nav.py") as m:
        me = os.getpid()
        before = set(children(me))

        def quick() -> int:
            return os.getpid()

        def long() -> int:
            time.sleep(30)
            return os.getpid()

        def charged() -> int:  # as if it used 2 s of the student's code
            m.wall_used += 2.0
            return os.getpid()

        started: list[str] = []
        tasks = {"a": quick, "b": quick, "maybe_long": long, "maybe_charged": charged, "maybe_quick": charged}
        with runs.Pool(m, tasks, jobs=2, started=started.append) as pool:
            pool.submit(["maybe_charged", "maybe_long", "maybe_quick"], speculative=True)
            pool.submit(["a", "b"])
            got = pool.take(["a", "b"])  # the needed runs first
            assert me not in got.values()
            used = m.wall_used
            for _ in range(200):  # the idle workers start the speculative runs
                pool.poll()
                if "\"maybe_charged\"" in pool.results:
                    break
                time.sleep(0.01)
            assert "\"maybe_charged\"" in pool.results  # it ran, on a worker that had nothing else to do
            t0 = time.monotonic()
            pool.cancel(["maybe_charged", "maybe_long"])  # the running one stopped, not waited for
            assert time.monotonic() - t0 < 20  # a hang, not a threshold
            assert m.wall_used == used  # a dropped run is not charged
            assert pool.take(["maybe_quick"])["maybe_quick"] != me
            assert m.wall_used == used + 2.0  # a needed one is
            with pytest.raises(KeyError):
                pool.take(["maybe_long"])  # dropped: no longer a run of this pool
        assert started[:2] == ["a", "b"] and "maybe_long" not in started  # a dropped run never said it started
        assert set(children(me)) == before
    ran: list[str] = []
    alone = {k: (lambda k=k: ran.append(k) or k) for k in "xy"}
    with runs.Pool(object(), alone, jobs=2) as pool:  # nothing to fork workers from
        pool.submit(["x"], speculative=True)
        pool.submit(["y"])
        assert pool.take(["y"]) == {"y": "y"} and ran == ["y"]  # alone: a speculative run is not started
        pool.cancel(["x"])
    assert ran == ["y"]


def test_the_default_is_the_cores_here_one_in_a_batch_worker_or_what_the_environment_says(monkeypatch):
    monkeypatch.delenv(runs.JOBS_ENV, raising=False)
    assert runs.default_jobs() == len(os.sched_getaffinity(0))
    monkeypatch.setenv(runs.JOBS_ENV, "1")
    assert runs.default_jobs() == 1


# --------------------------------------------------------------------------------- the wire, through the sandbox
KINDS = textwrap.dedent('''
    import numpy as np

    def ints():
        return np.arange(3)

    def flags():
        return np.array([True, False])

    def keyword(x, *, y=None):
        return [type(y).__name__, str(getattr(y, "dtype", "")), type(x).__name__]
''')


def test_arrays_keep_their_kind_both_ways_and_keywords_arrive_decoded(tmp_path):
    path = tmp_path / "kinds.py"
    path.write_text(KINDS)
    with RemoteModule(path) as m:
        ints, flags = m.ints(), m.flags()
        assert ints.dtype.kind == "i" and ints.tolist() == [0, 1, 2]
        assert flags.dtype == bool and flags.tolist() == [True, False]
        assert m.keyword(np.array([1, 2]), y=np.array([1.5])) == ["ndarray", "float64", "ndarray"]
        assert m.keyword((1, 2), y=(3, 4)) == ["tuple", "", "tuple"]


def test_step_answers_carry_only_what_changed_and_the_grader_keeps_the_rest(monkeypatch):
    replies: list[dict] = []
    real = bridge.NodeBridge._handle

    def handle(self, reply):  # what the child answered, as the grader received it
        if isinstance(reply, dict):
            replies.append(reply)
        return real(self, reply)

    monkeypatch.setattr(bridge.NodeBridge, "_handle", handle)
    with a3_module(HONEST / "assignment3" / "potential_fields_nav.py") as m:
        r = checks.drive(m, checks.open_field_world(), (8.0, 3.0), timeout=30.0)
    assert r.outcome == "success", r.message
    assert "subs" in replies[0] and "pubs" in replies[0] and "state" in replies[0]
    assert len(replies) > 100
    assert sum("subs" in x for x in replies) <= 3, "the endpoints were sent again and again"
    assert sum("state" in x for x in replies) < len(replies), "the unchanged state was sent again and again"
    assert sum("state" in x for x in replies) > 10  # ... and the changing forces were sent
