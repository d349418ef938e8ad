"""A grader-side failure never costs a student a point (issue #25, item 5).

1. Hidden scenarios are checked before anything is graded, each world loaded from exactly what
   travels to a worker: a world that includes a file outside its folder (the term's
   ``../../../../common/definitions/small_robot.vehicle.xml``, which loads on the
   instructor's machine and nowhere else) is refused, the include named, by a single grade, by a
   batch and by the command line, before a row is written.
2. A scenario the grader cannot run anyway (here a world with no robot in it: it loads, and the
   run cannot start) is a grader error: left out of the points, the maximum and the bonus gate,
   said in the ``error`` column and the summary, the batch's exit status 1; and a single grade,
   a batch on 1 and on 2 workers and one on Dask give the same rows.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from practica.cli import main as cli
from practica.course.registry import ItemSpec
from practica.grading.assignments.assignment3 import bonus_gate
from practica.grading.batch import BatchError, grade_batch
from practica.grading.grader import GradeError, grade, subtotals_of, totals_of
from practica.grading.items import GRADER_ERROR, Item, ScenarioRef

from .conftest import HONEST_NODE, PACKAGE_DIR, assignments_copy, gradebook_rows, hidden_scenarios


def _outside(dest: Path) -> Path:
    """A hidden folder whose robot is included by a relative path out of the folder (into this
    checkout's own definitions: it exists here, as a course's common folder does on the instructor's machine)."""
    folder = hidden_scenarios(dest, file="h1.yaml")
    lab = folder / "worlds" / "lab_robot.xml"
    rel = os.path.relpath(PACKAGE_DIR / "worlds" / "mvsim" / "definitions", folder / "worlds")
    lab.write_text(lab.read_text().replace("defs/", f"{rel}/"))
    return folder


def test_a_world_that_reaches_outside_its_folder_is_refused_before_anything_is_graded(tmp_path, capsys):
    hidden = _outside(tmp_path / "hidden")
    sub = assignments_copy(tmp_path / "ann" / "assignments", without_node=True)
    with pytest.raises(GradeError) as single:
        grade(sub, scenarios=hidden)
    for message in (str(single.value),):
        assert "small_robot.vehicle.xml" in message and "is outside the folder" in message
        assert "lab_robot.xml:" in message and "only the folder travels" in message
        assert "practica-hidden" not in message  # the instructor's folder, not the copy checked
    book = tmp_path / "grades.csv"
    with pytest.raises(BatchError, match="small_robot.vehicle.xml"):
        grade_batch([sub], book, scenarios=hidden, workers=1, progress=False, course_key=b"k" * 32)
    assert not book.exists() and not book.with_name("grades_reports").exists()
    assert cli(["grade", str(sub), "--scenarios", str(hidden), "--gradebook", str(book), "-q"]) == 2
    assert "small_robot.vehicle.xml" in capsys.readouterr().err
    # the fix the message says: the file copied into the folder, included by a path inside it
    (hidden / "worlds" / "lab_robot.xml").write_text((hidden / "worlds" / "lab_robot.xml").read_text().replace(
        os.path.relpath(PACKAGE_DIR / "worlds" / "mvsim" / "definitions", hidden / "worlds") + "/", "defs/"))
    from practica.grading.hidden import travelling

    assert travelling(hidden)


def test_a_scenario_file_that_would_not_travel_is_refused(tmp_path):
    hidden = hidden_scenarios(tmp_path / "hidden", file="h1.yaml")
    (tmp_path / "elsewhere.yaml").write_text((hidden / "h1.yaml").read_text().replace("secret_field", "other"))
    (hidden / "h2.yaml").symlink_to(tmp_path / "elsewhere.yaml")
    from practica.grading.hidden import travelling

    with pytest.raises(GradeError, match="h2.yaml would not travel"):
        travelling(hidden)


def _item(id_: str, points: float, max_points: float, bonus: float = 0.0, grader_error: bool = False, **details):
    return Item(id_, "assignment3", id_, points, max_points, "error" if grader_error else "pass", "",
                bonus_points=bonus, details={"grader_error": True} if grader_error else details)


def test_a_grader_error_counts_for_nothing_in_the_totals():
    from dataclasses import asdict

    items = [asdict(i) for i in (_item("a", 4, 4), _item("h", 0, 4, grader_error=True), _item("b", 1, 0, bonus=1))]
    assert totals_of(items) == {"total": 4.0, "max_total": 4.0, "required": 4.0, "bonus": 1.0, "bonus_max_total": 1.0}
    assert subtotals_of(items)["assignment3"] == {"points": 4.0, "max_points": 4.0, "bonus": 1.0, "bonus_max": 1.0}


def test_the_bonus_gate_does_not_read_a_grader_error():
    graded = ItemSpec("a3.scenario.open_field", "open", 4, check=ScenarioRef("a3.scenario.open_field", "open_field",
                                                                            Path("x")))
    hidden = ItemSpec("a3.hidden.h", "h", 4, check=ScenarioRef("a3.hidden.h", "h", Path("y"), hidden=True))
    done = {graded.id: _item(graded.id, 4, 4, outcome="success"), hidden.id: _item(hidden.id, 0, 4, grader_error=True)}
    assert bonus_gate([graded, hidden], done) is None  # the grader's failure gates no one
    done[hidden.id] = _item(hidden.id, 0, 4, outcome="collision")
    assert bonus_gate([graded, hidden], done) == "1 hidden scenario(s)"


# --------------------------------------------------------------------------------- a run the grader cannot start
NO_ROBOT_RUBRIC = ("assignment3:\n  scenarios:\n    graded: [open_field]\n    bonus: [goal_near_wall]\n"
                   "    unlisted: skip\n")


@pytest.fixture(scope="module")
def no_robot(tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("no_robot")
    hidden = hidden_scenarios(d / "hidden", file="h1.yaml")
    world = (PACKAGE_DIR / "scenarios" / "worlds" / "open_field.world.xml").read_text()
    assert '<include file="lab_robot.xml" />' in world
    (hidden / "worlds" / "empty.world.xml").write_text(world.replace('<include file="lab_robot.xml" />', ""))
    text = (hidden / "h1.yaml").read_text().replace("worlds/open_field.world.xml", "worlds/empty.world.xml")
    (hidden / "h1.yaml").write_text(text)
    rubric = d / "rubric.yaml"
    rubric.write_text(NO_ROBOT_RUBRIC)
    sub = assignments_copy(d / "ann" / "assignments", HONEST_NODE.read_text())
    return {"dir": d, "hidden": hidden, "rubric": rubric, "sub": sub, "key": d / "course.key"}


def _points(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in ("closest_match", "similarity")}


@pytest.mark.sandbox
@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_scenario_the_grader_cannot_run_costs_nothing_and_every_way_of_grading_agrees(no_robot, capsys):
    distributed = pytest.importorskip("distributed")
    d, hid = no_robot["dir"], "a3.hidden.secret_field"
    opts = {"scenarios": no_robot["hidden"], "rubric": no_robot["rubric"], "course_key": no_robot["key"],
            "progress": False, "hand_back": False}
    # alone, on the command line: the table says it, and the exit status
    assert cli(["grade", str(no_robot["sub"]), "--scenarios", str(no_robot["hidden"]), "--rubric",
                str(no_robot["rubric"]), "--course-key", str(no_robot["key"]), "-q", "--json"]) == 1
    single = json.loads(capsys.readouterr().out)
    by_id = {i["id"]: i for i in single["items"]}
    assert by_id[hid]["details"]["grader_error"] is True and "the world has no vehicle" in by_id[hid]["feedback"]
    assert single["grader_errors"] == [{"id": hid, "title": by_id[hid]["title"], "feedback": by_id[hid]["feedback"]}]
    counted = [i for i in single["items"] if i["id"] != hid and not (i["bonus_points"] and not i["max_points"])]
    assert single["max_total"] == pytest.approx(sum(i["max_points"] for i in counted))  # not held against anyone
    assert single["total"] == pytest.approx(sum(i["points"] for i in counted))
    bonus = by_id["a3.scenario.goal_near_wall"]
    assert bonus["details"].get("bonus_gate") is not False and not bonus["feedback"].startswith("not run")
    # in batches: 1 worker, 2 workers (the command line: exit status 1), a Dask cluster
    one = grade_batch([no_robot["sub"]], d / "one.csv", workers=1, **opts)
    code = cli(["grade", str(no_robot["sub"]), "--gradebook", str(d / "two.csv"), "--workers", "2", "-q",
                "--scenarios", str(no_robot["hidden"]), "--rubric", str(no_robot["rubric"]),
                "--course-key", str(no_robot["key"])])
    out = capsys.readouterr()
    assert code == 1 and "1 with grader errors" in out.out and f"grader error: ann: {GRADER_ERROR}" in out.err
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        grade_batch([no_robot["sub"]], d / "dask.csv", dask=c.scheduler_address, **opts)
    rows = [gradebook_rows(d / f"{b}.csv")["ann"] for b in ("one", "two", "dask")]
    assert _points(rows[0]) == _points(rows[1]) == _points(rows[2])
    row = rows[0]
    assert row["error"].startswith(f"{GRADER_ERROR}: the grader could not run 1 item(s) ({hid})")
    assert float(row["total"]) == single["total"] and float(row["max_total"]) == single["max_total"]
    assert row[hid] == "0" and len(one.grader_errors) == 1 and one.errors == []
    # the export leaves the student out (the LMS keeps what it has) rather than send a grade the grader owes
    from practica.gradebook.export import export

    res = export(d / "one.csv", "csv", d / "out.csv")
    assert res.rows == 0 and any("grader error" in w for w in res.warnings)
