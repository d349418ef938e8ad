"""Feedback to hand back, and the batch's similarity pass, on a real batch.

The class: ``ana`` hands in the honest node of ``tests/data/submissions/honest_tuples_tf``, ``ben``
the same file with its names changed and a function moved (a flagged pair), ``cat`` the pieces
that call ``practica.nav.fields`` (``tests/data/own_work/delegate_import``), and ``dan`` a zip
that is not a zip; the batch runs one hidden scenario. Beside the gradebook come
``grades.similarity.csv``, ``grades.similarity.html`` (named after the gradebook: a second one in
the folder has its own) and ``grades_feedback/<name>.md`` with its plain-text twin ``<name>.txt``,
which must be safe to give each student: items, points and feedback lines, a repeated line said
once; no hidden scenario text, no other student's name or code, no path of the grader's machine,
"referred to the instructor" for a flagged pair; the ``.txt`` without Markdown escapes or HTML
entities (an LMS comment box shows them as they are).
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

from practica.cli import main as cli
from practica.grading.batch import grade_batch
from practica.grading.handback import feedback
from practica.grading.intake.submission import make_submission

from .class_cases import renamed_copy
from .conftest import HONEST_NODE as HONEST
from .conftest import REPO_ROOT as ROOT
from .conftest import assignments_copy, gradebook_header, gradebook_rows

DELEGATE = ROOT / "tests" / "data" / "own_work" / "delegate_import" / "assignment3" / "potential_fields_nav.py"
#: the conftest's ``hidden`` scenario
HIDDEN_NAME = "secret_field"
HIDDEN_GOAL = "[9.0, -2.0]"


def _student(d: Path, name: str, node_text: str) -> Path:
    return assignments_copy(d / name / "assignments", node_text)


@pytest.fixture(scope="module")
def batch(tmp_path_factory, hidden, one_scenario_rubric):
    d = tmp_path_factory.mktemp("class")
    ana, _, _ = make_submission(d / "ana.zip", assignments=_student(d, "ana", HONEST.read_text()), notebooks=None)
    ben, _, _ = make_submission(d / "ben.zip", assignments=_student(d, "ben", renamed_copy(HONEST.read_text())),
                                notebooks=None)
    cat = _student(d, "cat", DELEGATE.read_text()).parent
    dan = d / "dan.zip"
    dan.write_bytes(b"PK\x03\x04 not a zip")
    book = tmp_path_factory.mktemp("out") / "grades.csv"
    res = grade_batch([ana, ben, cat, dan], book, workers=2, scenarios=hidden, rubric=one_scenario_rubric,
                      progress=False)
    return book, res, d


pytestmark = [pytest.mark.sandbox]


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_batch_writes_similarity_and_the_gradebook_names_the_closest_match(batch):
    book, res, _ = batch
    header = gradebook_header(book)
    assert header[-3:] == ["closest_match", "similarity", "error"]
    rows = gradebook_rows(book)
    assert rows["ana"]["closest_match"] == "ben" and rows["ben"]["closest_match"] == "ana"
    assert float(rows["ana"]["similarity"]) >= 0.5
    assert float(rows["cat"]["similarity"]) < 0.5 and rows["dan"]["closest_match"] == ""
    assert not book.with_name("similarity.csv").exists()  # named after its gradebook
    with open(book.with_name("grades.similarity.csv"), newline="") as f:
        pairs = list(csv.DictReader(f))
    assert pairs and list(pairs[0]) == ["a", "b", "similarity", "flagged"]
    flagged = {frozenset((p["a"], p["b"])) for p in pairs if p["flagged"] == "yes"}
    assert flagged == {frozenset(("ana", "ben"))}, pairs
    page = book.with_name("grades.similarity.html").read_text()
    assert "ana" in page and "ben" in page and "<script" not in page and "lines " in page and "<mark>" in page
    assert "Group 1: 2 members, 1 flagged pair(s)" in page
    assert res.similarity_seconds > 0 and len(res.similarity.pairs) == len(pairs)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_honest_submission_still_gets_every_automatic_point(batch):
    book, res, _ = batch
    import json

    report = json.loads((res.reports / "ana.json").read_text())
    lost = [(i["id"], i["points"], i["feedback"]) for i in report["items"]
            if i["assignment"] == "assignment3" and i["points"] < i["max_points"] and not i.get("manual")]
    assert not lost, lost
    cat = gradebook_rows(book)["cat"]
    assert float(cat["assignment3"]) == 0 and cat["a3.hidden.secret_field"] == "0"


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_each_feedback_file_is_safe_to_hand_back(batch, hidden):
    book, res, klass = batch
    folder = feedback.feedback_dir(book)
    files = {p.stem: p.read_text() for p in folder.glob("*.md")}
    assert set(files) == {"ana", "ben", "cat", "dan"}
    machine = [str(klass), str(book.parent), str(hidden), str(ROOT), "/tmp", "/submission", "practica-"]
    others = {"ana": ("ben", "cat", "dan"), "ben": ("ana", "cat", "dan"), "cat": ("ana", "ben", "dan"),
              "dan": ("ana", "ben", "cat")}
    for name, text in files.items():
        assert text.startswith(f"# Feedback: {name}\n")
        assert HIDDEN_NAME not in text and "(9.0, -2.0)" not in text and "known:" not in text, name
        assert not [m for m in machine if m in text], (name, [m for m in machine if m in text])
        assert not [o for o in others[name] if re.search(rf"\b{o}\b", text)], name
        assert "def " not in text and "import " not in text  # nobody's code
    for name in ("ana", "ben"):
        assert "Similarity: referred to the instructor\n" in files[name]
    assert "Similarity: nothing to report" in files["cat"]
    ana = files["ana"]
    assert "**Total: " in ana and "## Assignment 3 (Potential-fields reactive navigation): " in ana
    assert re.search(r"- \*\*hidden scenario 1\*\*: 4 / 4, reached the goal\n", ana), ana
    assert re.search(r"\(bug 1\)\*\*: (\d+) / \1, pass\n  - ", ana), ana
    cat = files["cat"]
    assert "attractive\\_force uses practica.nav.fields (practica's own navigation code)" in cat
    assert re.search(r"- \*\*hidden scenario 1\*\*: 0 / 4, not ", cat), cat
    assert "could not be graded" in files["dan"] and "dan.zip" in files["dan"]
    for name, text in files.items():  # a feedback line is said once
        lines = [line for line in text.splitlines() if line.startswith("  - ")]
        assert len(lines) == len(set(lines)), (name, [x for x in lines if lines.count(x) > 1])


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_each_feedback_has_a_plain_text_twin_for_an_lms_comment_box(batch):
    book, _, _ = batch
    folder = feedback.feedback_dir(book)
    for md_file in folder.glob("*.md"):
        text = md_file.with_suffix(".txt").read_text()
        md_text = md_file.read_text()
        assert text.startswith(f"Feedback: {md_file.stem}\n") and "**" not in text and "\\_" not in text, md_file.stem
        assert not re.search(r"&(gt|lt|amp);", text) and "# " not in text
        # the same lines, less the markup
        unmarked = [re.sub(r"\\(.)", r"\1", line.replace("**", "")).replace("&gt;", ">").replace("&lt;", "<")
                    .replace("&amp;", "&").removeprefix("## ").removeprefix("# ") for line in md_text.splitlines()]
        assert unmarked == text.splitlines(), md_file.stem
    assert "laser_to_world_points" in (folder / "cat.txt").read_text()  # as written, not as Markdown escapes it


def test_feedback_lines_are_escaped_and_carry_no_paths_or_hidden_text():
    report = {"total": 3.0, "max_total": 8.0, "assignments": {"assignment3": {"points": 3.0, "max_points": 8.0}},
              "items": [
                  {"id": "a3.check.attraction", "assignment": "assignment3", "title": "Attraction [x](http://e)",
                   "points": 3.0, "max_points": 4.0, "status": "partial", "bonus_points": 0.0, "details": {},
                   "feedback": "your code raised ValueError: <img src=x onerror=1> *boom* "
                               "(at /tmp/practica-stage-1a2b/files/potential_fields_nav.py:12)\nsecond line"},
                  {"id": "a3.hidden.secret_field", "assignment": "assignment3", "title": "Scenario hidden: secret_field",
                   "points": 0.0, "max_points": 4.0, "status": "fail", "bonus_points": 0.0,
                   "details": {"outcome": "collision"},
                   "feedback": "collided with the crate at (9.0, -2.0) at t=3.0 s"}]}
    text = feedback.render("eve", report, titles={"assignment3": "Assignment 3"})
    assert "<img" not in text and "&lt;img src=x onerror=1&gt; \\*boom\\*" in text
    assert "\\[x\\](http://e)" in text and "/tmp" not in text and "potential\\_fields\\_nav.py:12" in text
    assert "  - second line" in text
    assert "secret" not in text and "crate" not in text and "9.0" not in text
    assert "- **hidden scenario 1**: 0 / 4, collided" in text
    assert text.rstrip().endswith("Similarity: nothing to report")
    flagged = feedback.render("eve", report, flagged=True)
    assert flagged.rstrip().endswith("Similarity: referred to the instructor")
    assert feedback.scrub_paths("C:\\Users\\bob\\x.py and /home/x/y.py but 1/D^2 and m/s") == \
        "x.py and y.py but 1/D^2 and m/s"


def _item(iid: str, title: str, points: float, max_points: float, status: str, fb: str, bonus: float = 0.0) -> dict:
    return {"id": iid, "assignment": "assignment3", "title": title, "points": points, "max_points": max_points,
            "bonus_points": bonus, "status": status, "details": {}, "feedback": fb}


def test_a_repeated_line_is_said_once_and_the_points_stay():
    gate = "not run: bonus points go to a node that reaches the goal in every graded scenario first, and yours " \
           "did not in door_centred"
    items = [_item("a3.scenario.open_field", "Scenario open_field", 4.0, 4.0, "pass", "reached the goal in 9 s"),
             _item("a3.scenario.door_centred", "Scenario door_centred", 0.0, 4.0, "fail", "timed out -> 6 m short")]
    items += [_item(f"a3.scenario.{n}", f"Scenario {n} (bonus)", 0.0, 0.0, "fail", gate, 1.0)
              for n in ("forest_s1", "forest_s2", "u_trap")]
    items += [_item("a3.check.heading", "Heading (bug 4)", 0.0, 2.0, "todo", "not implemented yet (whole node)"),
              _item("a3.check.force_sum", "Forces add (bug 6)", 0.0, 2.0, "todo", "not implemented yet (whole node)")]
    report = {"total": 4.0, "max_total": 12.0, "items": items,
              "assignments": {"assignment3": {"points": 4.0, "max_points": 12.0}}}
    text = feedback.render("eve", report)
    assert text.count("not run: bonus points go") == 1
    mixed = feedback.render("eve", {**report, "items": [
        _item("a3.scenario.door_centred", "Scenario door_centred", 0.0, 4.0, "todo", "not run: nothing yet"),
        _item("a3.scenario.u_trap", "Scenario u_trap (bonus)", 0.0, 0.0, "todo", "not run: nothing yet", 1.0)]})
    assert "- **2 scenarios: door\\_centred, u\\_trap (bonus)**: 0 / 4 in all, +0 bonus (of 1), todo\n" in mixed
    assert "- **3 scenarios (bonus): forest\\_s1, forest\\_s2, u\\_trap**: +0 bonus (of 1) each, fail\n" \
           "  - not run: bonus points go" in text
    assert "- **Heading (bug 4); Forces add (bug 6) (2 items)**: 0 / 2 each, todo\n  - not implemented yet" in text
    assert "- **Scenario open\\_field**: 4 / 4, pass\n" in text and "**Total: 4 / 12**" in text
    plain = feedback.render("eve", report, style=feedback.PLAIN)
    assert "- 3 scenarios (bonus): forest_s1, forest_s2, u_trap: +0 bonus (of 1) each, fail\n" in plain
    assert "  - timed out -> 6 m short" in plain and "Total: 4 / 12" in plain and "*" not in plain
    assert plain.splitlines()[0] == "Feedback: eve"


def test_the_plain_text_shows_a_students_markup_as_text_and_no_control_characters():
    report = {"total": 0.0, "max_total": 4.0, "assignments": {"assignment3": {"points": 0.0, "max_points": 4.0}},
              "items": [_item("a3.check.attraction", "Attraction", 0.0, 4.0, "error",
                              "your code raised ValueError: <img src=x onerror=1> *boom* \x1b[2J done "
                              "(at /tmp/practica-stage-1a2b/files/potential_fields_nav.py:12)")]}
    plain = feedback.render("eve", report, style=feedback.PLAIN)
    assert "<img src=x onerror=1> *boom* \\x1b[2J done (at potential_fields_nav.py:12)" in plain
    assert "\x1b" not in plain and "/tmp" not in plain and "&lt;" not in plain


def test_two_gradebooks_in_one_folder_keep_their_own_similarity_files(tmp_path):
    class Sub:
        def __init__(self, name: str, path: Path):
            self.name, self.path = name, path

    subs = [Sub(n, _student(tmp_path, n, HONEST.read_text()).parent) for n in ("eve", "fay")]
    for book in ("a.csv", "b.csv"):
        rows = {s.name: {"submission": s.name, "error": "not graded"} for s in subs}
        feedback.batch_pass(tmp_path / book, subs, rows, tmp_path / "reports")
    for stem in ("a", "b"):
        assert (tmp_path / f"{stem}.similarity.csv").is_file() and (tmp_path / f"{stem}.similarity.html").is_file()
        assert {p.name for p in (tmp_path / f"{stem}_feedback").iterdir()} == \
            {"eve.md", "eve.txt", "eve.json", "fay.md", "fay.txt", "fay.json"}
    assert not (tmp_path / "similarity.csv").exists() and not (tmp_path / "similarity.html").exists()


def test_the_pass_reads_text_and_never_runs_student_code(tmp_path):
    marker = tmp_path / "ran.txt"
    node = HONEST.read_text() + f"\nopen({str(marker)!r}, 'w').write('ran')\n"
    work = _student(tmp_path, "eve", node)
    book = tmp_path / "grades.csv"

    class Sub:
        name, path = "eve", work.parent

    rows = {"eve": {"submission": "eve", "error": "not graded"}}
    result = feedback.batch_pass(book, [Sub], rows, tmp_path / "reports")
    assert not marker.exists()
    assert rows["eve"]["similarity"] < 0.5 and not result.flagged("eve")  # honest: nothing flagged
    assert "could not be graded" in (tmp_path / "grades_feedback" / "eve.md").read_text()


def test_against_needs_a_gradebook_and_a_folder(tmp_path, capsys):
    assert cli(["grade", str(tmp_path), "--against", str(tmp_path)]) == 2
    assert "--against" in capsys.readouterr().err
    assert cli(["grade", str(tmp_path), "--gradebook", str(tmp_path / "g.csv"), "--against",
                str(tmp_path / "nope")]) == 2
    assert "not a folder" in capsys.readouterr().err
