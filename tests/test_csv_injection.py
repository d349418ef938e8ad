"""CSV injection (OWASP; CWE-1236), red-teamed: no CSV practica writes can run a formula.

A class hands in through ``practica submit`` with each dangerous first character (``=``, ``+``,
``-``, ``@``, tab, carriage return) planted in the student's name, ID, zip file name, roster email
and hand-scoring comment. ``=+-@`` IDs are refused by ``practica submit`` and by a batch without a
roster, and allowed only because the roster lists them (the manifest is rewritten, as an older
practica or a hand would leave it); one zip with such an ID that is on no roster is refused by the
batch. The batch grades them (Assignments 1 to 3 without the Assignment 3 module: the manual items
are there, no sandbox starts) into a gradebook with its roster report and similarity table; then
the hand-scoring sheet is written, filled in, merged back (``--resume --manual``), written again,
rescored, and exported in the three layouts. Every CSV is read back with Python's csv module, as a
spreadsheet sees its cells: none begins with a dangerous character unless it is a plain number,
and the points are numbers. Through practica's own readers every text is the one planted, after
any number of rounds, and the grades do not change.
"""

from __future__ import annotations

import csv
import io
import json
import re
import zipfile
from pathlib import Path

import pytest

from practica.cli import main as cli
from practica.gradebook import csvsafe
from practica.gradebook.book import FIXED_COLUMNS, read_gradebook, write_gradebook
from practica.gradebook.export import export
from practica.gradebook.roster import StatusRow, check_id, read_roster, write_status
from practica.gradebook.template import write_template
from practica.grading.batch import collect_submissions, grade_batch
from practica.grading.batch.rescore import rescore
from practica.grading.handback import similarity
from practica.grading.handback.feedback import batch_pass
from practica.grading.intake.submission import MANIFEST, read_manifest

from .conftest import REPO_ROOT, assignments_copy, with_manifest

PREFIXES = ("=", "+", "-", "@", "\t", "\r")
LINK = 'HYPERLINK("http://x","click")'
WRITEUP = "a3.manual.writeup"


def _raw_cells(path: Path) -> list[list[str]]:
    """The cells as a spreadsheet sees them: the csv module's parse, nothing undone."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))


def _unsafe(path: Path) -> list[str]:
    """Cells of ``path`` a spreadsheet would evaluate: a dangerous first character, not a number."""
    return [c for row in _raw_cells(path) for c in row
            if c and c[0] in csvsafe.DANGEROUS and not csvsafe.is_number(c)]


def _marked(path: Path) -> list[str]:
    return [c for row in _raw_cells(path) for c in row if c[:1] == csvsafe.MARK]


def _show(path: Path) -> None:
    print(f"--- {path.name}\n{path.read_bytes().decode('utf-8')!r}")


# ------------------------------------------------------------------------------------ the rule
@pytest.mark.parametrize("prefix", [*PREFIXES, "\0"])
def test_a_cell_that_would_start_a_formula_gets_a_quote_and_reads_back(prefix):
    text = f"{prefix}{LINK}"
    assert csvsafe.neutral(text) == "'" + text
    assert csvsafe.original(csvsafe.neutral(text)) == text


@pytest.mark.parametrize("text", ["-1.5", "+3", "-0", "2e-3", "-.5", "12", "0.25", "-1E+2"])
def test_a_number_stays_a_number(text):
    assert csvsafe.is_number(text) and csvsafe.neutral(text) == text and csvsafe.original(text) == text


@pytest.mark.parametrize("text", ["-1+1", "+1+1", "--1", "-", "-inf", "-1.5)", "@1", "=1", "-١٢"])
def test_what_only_looks_like_a_number_is_text(text):
    assert not csvsafe.is_number(text) and csvsafe.neutral(text) == "'" + text


@pytest.mark.parametrize("text", ["", "'", "''", "'Ahmed", "O'Neil", "'=x", "''=x", "'-1.5", "Ann", " =x", "a=b",
                                  "=", "'\t", "\r\n=x"])
def test_reading_back_is_lossless_whatever_the_text(text, tmp_path):
    """The quote the writer adds is the only one the reader drops: a name that has quotes of its
    own (``'Ahmed``, ``'=x``) comes back as it was, after any number of rounds."""
    assert csvsafe.original(csvsafe.neutral(text)) == text
    path = tmp_path / "t.csv"
    cell = text
    for _ in range(3):
        with open(path, "w", newline="", encoding="utf-8") as f:
            csvsafe.writer(f).writerow([cell, -1.5, 2, None])
        with open(path, newline="", encoding="utf-8") as f:
            cell, *rest = next(csvsafe.reader(f))
        assert cell == text and rest == ["-1.5", "2", ""]
    assert not _unsafe(path)


def test_no_csv_is_written_or_read_past_the_rule():
    """Every ``csv.writer``/``DictWriter``/``reader``/``DictReader`` of practica is csvsafe's: a new
    CSV cannot forget to neutralise its cells (or to undo it when it reads one back)."""
    raw = re.compile(r"\bcsv\.(writer|DictWriter|reader|DictReader)\(")
    offenders = [f"{p.relative_to(REPO_ROOT)}:{n}" for p in sorted((REPO_ROOT / "practica").rglob("*.py"))
                 if p.name != "csvsafe.py"
                 for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if raw.search(line)]
    assert not offenders, f"use practica.gradebook.csvsafe, not the csv module's writer/reader: {offenders}"


# ------------------------------------------------------------------------ every writer, directly
def test_every_writer_neutralises_each_prefix_and_keeps_numbers(tmp_path):
    """The writers fed the prefixes directly (the intake strips tabs and line breaks off names and
    IDs, so the red team below cannot bring those to every writer)."""
    texts = [f"{p}{LINK}" for p in PREFIXES]
    book = tmp_path / "g.csv"
    rows = [{"submission": f"{p}sub", "student_id": t, "name": t, "sha256": "0", "total": -1.5, "max_total": "64",
             "a3.manual.writeup": "-2", "error": ""} for p, t in zip(PREFIXES, texts, strict=True)]
    write_gradebook(book, rows, ["a3.manual.writeup"])
    status = write_status(tmp_path / "g.roster.csv", [StatusRow(t, t, t, "submitted", [t, t]) for t in texts])
    pairs = [similarity.Pair(t, t, 0.5, True) for t in texts]
    sim = tmp_path / "similarity.csv"
    similarity.write_csv(sim, similarity.Result(pairs, {}, {}, []))
    for path in (book, status, sim):
        _show(path)
        assert not _unsafe(path) and len(_marked(path)) >= len(texts)
    raw = {r[0]: r for r in _raw_cells(book)[1:]}
    assert {r[FIXED_COLUMNS.index("total")] for r in raw.values()} == {"-1.5"}  # a number, as it was
    back = read_gradebook(book)
    assert [r["name"] for r in back] == texts and [r["submission"] for r in back] == [f"{p}sub" for p in PREFIXES]
    assert {r["total"] for r in back} == {"-1.5"} and {r["a3.manual.writeup"] for r in back} == {"-2"}


# --------------------------------------------------------------------------------- the red team
def _assignments(dest: Path, code: bool = False) -> Path:
    """All three assignments without the Assignment 3 module: its manual items are declared, and
    nothing runs in a sandbox; ``code``: with the module and some code of the student's own (for
    the similarity pass, which only reads it)."""
    assignments_copy(dest, without_node=not code)
    if not code:
        return dest
    module = dest / "assignment3" / "potential_fields_nav.py"
    with open(module, "a", encoding="utf-8") as f:
        f.write("\n\ndef shared_helper(readings, limit):\n    kept = []\n    for index, value in enumerate(readings):\n"
                "        if value < limit and index % 2 == 0:\n            kept.append(value * 0.5 + index)\n"
                "        elif value > 2 * limit:\n            kept.append(limit - value / 3.0)\n"
                "    return sorted(kept, reverse=True)[: max(1, len(kept) // 2)]\n")
    return dest


def _submit(work: Path, out: Path, *student: str) -> int:
    """``practica submit`` of ``work`` (an ``assignments/``) into ``out``, no notebooks; ``student``
    as ``--opt=VALUE``, so that a value may begin with ``-``."""
    (work.parent / "notebooks").mkdir(exist_ok=True)
    return cli(["submit", "--assignments", str(work), "--notebooks", str(work.parent / "notebooks"),
                "--output", str(out), *student])


def _set_id(zip_path: Path, student_id: str) -> None:
    """The manifest's student ID rewritten, as an older practica or a hand would have left it."""
    with zipfile.ZipFile(zip_path) as zf:
        student = json.loads(zf.read(MANIFEST))["student"]
    with_manifest(zip_path, student={**student, "id": student_id})


def _student_id(k: int, prefix: str) -> str:
    return "@SUM(1+1)" if prefix == "@" else f"{prefix}SUM({k}+1)" if prefix in "=+-" else f"{prefix}s{k}"


@pytest.fixture(scope="module")
def klass(tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("injection")
    work = _assignments(d / "work" / "assignments")
    roster = [["id", "name", "email"]]
    zips = []
    for k, p in enumerate(PREFIXES):
        sid, out = _student_id(k, p), d / f"{p}zip{k}.zip"  # the file's name too: the roster report lists it
        typed = sid if p in "\t\r" else f"s{k}"  # submit refuses the others (tested below); the roster allows them
        assert _submit(work, out, f"--student={typed}", f"--name={p}{LINK}") == 0  # --opt=VALUE: a value may begin with -
        if typed != sid:
            _set_id(out, sid)
        roster.append([sid, "", f"{p}mail{k}@uni.edu"])  # no roster name: the student's own is kept
        zips.append(out.name)
    intruder = d / "intruder.zip"
    assert _submit(work, intruder, "--student=s9", f"--name={LINK}") == 0
    _set_id(intruder, "@SUM(9+9)")  # on no roster: refused
    zips.append(intruder.name)
    with open(d / "roster.csv", "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows(roster)  # as an LMS exports it: nothing neutralised
    book = d / "grades.csv"
    opts = {"workers": 1, "progress": False, "course_key": b"k" * 32, "roster": d / "roster.csv"}
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(d)  # the zips by relative paths, so their dangerous names reach the roster report
        first = grade_batch(zips, book, **opts)
        before = book.read_bytes()
        sheet = d / "manual.csv"
        write_template(book, sheet)
        filled = _fill(sheet, d / "filled.csv")
        again = grade_batch(zips, book, resume=True, manual=filled, **opts)
    # the similarity pass of the batch (text only) on two of them handed in with code: the table
    # names the submissions, and ``-SUM(2+1)``'s is ``-SUM_2_1``
    coded = _assignments(d / "work" / "coded" / "assignments", code=True)
    pair = []
    for k in (0, 2):
        out = d / "coded" / f"{k}.zip"
        assert _submit(coded, out, f"--student=s{k}") == 0
        _set_id(out, _student_id(k, PREFIXES[k]))
        pair.append(out)
    subs = collect_submissions(pair, read_roster(d / "roster.csv")).submissions
    sim = batch_pass(d / "coded" / "grades.csv", subs, {}, d / "coded" / "reports")
    assert sim.pairs and {sim.pairs[0].a, sim.pairs[0].b} == {"-SUM_2_1", "SUM_0_1"} and sim.pairs[0].flagged
    write_template(book, d / "manual2.csv")
    rescore(book, None, d / "rescored.csv")
    exports = {}
    for fmt, key in (("csv", "idnumber"), ("moodle", "email"), ("canvas", "idnumber")):
        exports[fmt] = export(book, fmt, d / f"export_{fmt}.csv", key=key, roster=d / "roster.csv")
    return {"dir": d, "book": book, "first": first, "again": again, "before": before, "exports": exports,
            "zips": zips}


def _fill(sheet: Path, out: Path) -> Path:
    """The sheet filled in as a spreadsheet saves it: points and a comment with each prefix; in
    half the rows the quote before an ID dropped (a spreadsheet that showed it as a text marker)."""
    rows = _raw_cells(sheet)
    at = {c: rows[0].index(c) for c in ("item", "points", "comment_to_student")}
    for n, row in enumerate(r for r in rows[1:] if r[at["item"]] == WRITEUP):
        p = PREFIXES[n % len(PREFIXES)]
        row[at["points"]], row[at["comment_to_student"]] = "1.5", f"{p}1 for the plot; {p}{LINK}"
        if n % 2 and row[0].startswith("'"):
            row[0] = row[0][1:]
    with open(out, "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows(rows)
    return out


def test_submit_refuses_an_id_that_would_start_a_formula_naming_it(tmp_path, capsys):
    work = _assignments(tmp_path / "assignments")
    for sid in ("@SUM(1+1)", "=1+1", "+1", "-s1", "s1;=1", "a b", "x" * 65):
        assert _submit(work, tmp_path / "s.zip", f"--student={sid}") == 2
        err = capsys.readouterr().err
        assert sid[:64] in err and "refused" in err and "letters" in err and "digits" in err, err
        assert not (tmp_path / "s.zip").exists()
        with pytest.raises(ValueError, match="is refused: an ID is 1-64 letters"):
            check_id(sid)
    for sid in ("s1234567", "Ann.Lee@uni.edu", "20231234", "ab_c-d.e"):
        assert check_id(f" {sid} ") == sid


def test_a_batch_without_a_roster_refuses_such_an_id_naming_it(klass):
    d = klass["dir"]
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(d)
        got = collect_submissions(klass["zips"], None)
    subs = {Path(s.path).name: s for s in got.submissions}
    for k, p in enumerate(PREFIXES[:4]):
        sid = _student_id(k, p)
        sub = subs[f"{p}zip{k}.zip"]
        assert sub.student_id == "" and sub.name.endswith(f"zip{k}")  # graded as its file, no ID
        assert any(repr(sid) in w and "refused" in w and "named by its file" in w for w in got.warnings), got.warnings
    assert read_manifest(d / "intruder.zip")["student"]["id"] == "@SUM(9+9)"


def test_the_red_team_reads_back_as_text_from_every_csv(klass):
    d = klass["dir"]
    files = [klass["book"], d / "grades.roster.csv", d / "coded" / "grades.similarity.csv", d / "manual.csv", d / "manual2.csv",
             d / "rescored.csv", *(e.path for e in klass["exports"].values())]
    for path in files:
        _show(path)
        assert path.is_file() and not _unsafe(path), (path.name, _unsafe(path))
        assert _marked(path), f"{path.name}: the red team planted nothing in it?"
    # the roster allowed the =+-@ IDs: neutralised, and the intruder's refused, naming it
    rows = {r["student_id"]: r for r in read_gradebook(klass["book"])}
    for k, p in enumerate(PREFIXES):
        sid = _student_id(k, p).strip()
        assert rows[sid]["name"] == (f"{p}{LINK}".strip() if p in "\t\r" else f"{p}{LINK}")
    assert "" in rows and rows[""]["submission"] == "intruder" and rows[""]["name"] == ""
    assert any("'@SUM(9+9)'" in w and "not on the roster" in w for w in klass["first"].warnings)
    assert "'@SUM(1+1)" in klass["book"].read_text(encoding="utf-8")
    with open(d / "grades.roster.csv", newline="", encoding="utf-8") as f:
        status = list(csvsafe.DictReader(f))  # read back: the IDs, emails and file names as planted
    assert [(r["id"], r["email"], r["submissions"]) for r in status[:len(PREFIXES)]] == \
           [(_student_id(k, p).strip(), f"{p}mail{k}@uni.edu".strip(), f"{p}zip{k}.zip") for k, p in enumerate(PREFIXES)]
    assert read_roster(d / "roster.csv").get("@SUM(1+1)").email == "@mail3@uni.edu"


def test_the_points_are_numbers_and_the_rounds_change_no_grade(klass):
    d, book = klass["dir"], klass["book"]
    header, *rows = _raw_cells(book)
    points = [c for c in header if c in {"required", "bonus", "total", "max_total"} or c.startswith("assignment")]
    for row in rows:
        cells = dict(zip(header, row, strict=True))
        if cells["error"]:
            continue
        for c in points:
            float(cells[c])  # a number a spreadsheet reads as one, never behind a quote
    assert klass["again"].hand_scored == 7 and klass["again"].skipped == 7  # every ID matched, nothing regraded
    again = {r["submission"]: r for r in read_gradebook(book)}
    first = {r["submission"]: r for r in csvsafe.DictReader(io.StringIO(klass["before"].decode(), newline=""))}
    for name, r in first.items():
        assert again[name][WRITEUP] == "1.5" and float(again[name]["total"]) == float(r["total"]) + 1.5
        assert {k: v for k, v in again[name].items() if k not in {WRITEUP, "total", "required", "assignment3"}} == \
               {k: v for k, v in r.items() if k not in {WRITEUP, "total", "required", "assignment3"}}
    rescored = {r["submission"]: r for r in read_gradebook(d / "rescored.csv")}
    assert rescored == again  # same rubric: the same gradebook, every text as planted
    sheet = list(csvsafe.DictReader(open(d / "manual2.csv", newline="", encoding="utf-8")))
    comments = {r["comment_to_student"] for r in sheet if r["item"] == WRITEUP}
    assert {f"{p}1 for the plot; {p}{LINK}".strip() for p in PREFIXES} == comments
    for fmt, res in klass["exports"].items():
        cells = _raw_cells(res.path)
        body = cells[2:] if fmt == "canvas" else cells[1:]
        grades = [c for row in body for c in row[len(row) - len(res.columns) - (2 if fmt == "csv" else 0):]]
        assert res.rows == 6 and grades and all(csvsafe.is_number(c) for c in grades), (fmt, grades)


# ------------------------------------------------------------------------------- one sheet reader
def _readers():
    from practica.gradebook.extensions import ExtensionError, read_extensions
    from practica.gradebook.manual import ManualError, read_scores
    from practica.grading.intake.lms_sheet import SheetError, read_sheet
    return [(lambda p: read_scores(p, {"a3.writeup": 2.0}), ManualError, "{p}: not a readable CSV"),
            (read_extensions, ExtensionError, "{p}: not a readable CSV"),
            (lambda p: read_sheet(p, "moodle"), SheetError, "--lms-sheet {p}: not a readable CSV")]


@pytest.mark.parametrize("case", range(3), ids=["manual", "extensions", "lms-sheet"])
def test_every_instructor_sheet_reads_a_spreadsheets_csv_and_refuses_one_that_is_not_text(tmp_path, case):
    read, error, message = _readers()[case]
    sheet = tmp_path / "sheet.csv"
    sheet.write_bytes(b"student_id,item,points\n\xff\xfe s1,a3.writeup,1\n")  # not UTF-8
    with pytest.raises(error) as err:
        read(sheet)
    assert str(err.value).startswith(message.format(p=sheet)), err.value
    assert "can't decode" in str(err.value)


def test_the_sheet_reader_reads_past_a_byte_order_mark_and_gives_each_cell_its_text(tmp_path):
    sheet = tmp_path / "sheet.csv"
    sheet.write_bytes("\ufeffstudent_id,name \ns1,'=1+1\n".encode())  # a spreadsheet's save; a neutralised cell
    header, rows = csvsafe.read_dicts(sheet)
    assert header == ["student_id", "name"]
    assert rows == [{"student_id": "s1", "name ": "=1+1"}]
