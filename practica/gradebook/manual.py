"""Items scored by hand: the instructor's scores and comments, merged into a gradebook.

The rubric declares them (``manual:`` in an assignment's section, or an assignment's own items
with ``manual=True``); the grader leaves them at 0 with status ``manual``. The instructor fills a
CSV (``practica grades template GRADEBOOK --output manual.csv`` writes it, with each student's
name and each item's title and maximum to read by), one row per student and item::

    student_id,name,submission,item,title,max,points,comment_to_student
    s1234,Ann Lee,alice,a3.manual.writeup,The write-up (scored by hand),6,5,clear; the local minimum is not discussed

(a sheet of one's own needs only ``student_id`` or ``submission``, ``item``, ``points`` and a
``comment``). The comment is handed back to that student word for word: a comment that names
another student of the class is a warning when it is merged (:func:`crossed_comments`).

and ``practica grade ... --gradebook F.csv --manual manual.csv`` merges it. The scores are kept
in the gradebook's sidecar (:func:`.book.read_meta`, under ``manual``; :func:`stored_scores`), so a regrade, ``--resume`` and
``practica grades rescore`` apply them again: a score typed once is never lost to a rerun. A row
is matched by ``student_id`` when it has one (a renamed zip still gets its scores), else by
``submission``. An empty ``points`` cell is "not scored yet" and changes nothing.

Nothing is merged from a file with a mistake in it: an unknown item or student, or points outside
0..max, is a :class:`ManualError` naming the file and the line.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from . import csvsafe
from .book import points_text, read_meta

#: the manual CSV's columns, in order (the least a hand-made sheet needs; more are allowed, ignored)
COLUMNS = ("student_id", "submission", "item", "points", "comment")
#: the sheet ``practica grades template`` writes: who (with the name), what (with the item's title
#: and maximum), the points, and the comment, whose header says where it goes: to the student, as written
COMMENT_COLUMN = "comment_to_student"
TEMPLATE_COLUMNS = ("student_id", "name", "submission", "item", "title", "max", "points", COMMENT_COLUMN)
#: a hand score's feedback when the instructor wrote no comment
SCORED = "scored by hand"


class ManualError(ValueError):
    """A manual-scores file that cannot be merged (the message names the file and the line)."""


@dataclass(frozen=True)
class Score:
    """One hand score: who (student id and/or submission), which item, the points, a comment."""

    student_id: str
    submission: str
    item: str
    points: float
    comment: str = ""
    source: str = ""  # "FILE line N", for the errors found once the students are known

    @property
    def who(self) -> tuple[str, str]:
        """The key a later score replaces this one by."""
        return ("id", self.student_id) if self.student_id else ("name", self.submission)

    def matches(self, submission: str, student_id: str = "") -> bool:
        if self.student_id:
            return self.student_id == student_id
        return self.submission == submission


def read_scores(path: str | Path, maxima: dict[str, float]) -> list[Score]:
    """The scored rows of the manual CSV ``path``, checked against ``maxima`` (each manual item's
    id and what it can earn). Rows with an empty ``points`` cell are skipped."""
    path = Path(path)
    if not path.is_file():
        raise ManualError(f"--manual {path}: no such file")
    try:
        header, rows = csvsafe.read_dicts(path)
    except csvsafe.UnreadableCSV as exc:
        raise ManualError(f"{path}: not a readable CSV ({exc})") from None
    missing = [c for c in ("item", "points") if c not in header]
    if missing or not {"student_id", "submission"} & set(header):
        raise ManualError(f"{path} line 1: expected the columns {','.join(COLUMNS)} (got {','.join(header) or 'none'}); "
                          "`practica grades template GRADEBOOK --output FILE` writes one to fill in")
    out: list[Score] = []
    seen: dict[tuple[Any, str], int] = {}
    for line, raw in enumerate(rows, start=2):
        row = {(k or "").strip(): (v or "").strip() for k, v in raw.items() if k is not None}
        where = f"{path} line {line}"
        if not any(row.values()):
            continue
        item = row.get("item", "")
        if item not in maxima:
            known = ", ".join(sorted(maxima)) or "none (the rubric declares no manual items)"
            raise ManualError(f"{where}: unknown manual item {item!r}; the manual items are: {known}")
        if not row.get("points"):
            continue
        try:
            points = float(row["points"])
        except ValueError:
            raise ManualError(f"{where}: points {row['points']!r} is not a number") from None
        top = maxima[item]
        if not math.isfinite(points) or points < 0 or points > top + 1e-9:
            raise ManualError(f"{where}: points {row['points']} for {item} out of 0..{points_text(top)}")
        sid, sub = row.get("student_id", ""), row.get("submission", "")
        if not sid and not sub:
            raise ManualError(f"{where}: give the student_id or the submission this score is for")
        score = Score(sid, sub, item, round(points, 2), row.get(COMMENT_COLUMN, row.get("comment", "")), where)
        key = (score.who, item)
        if key in seen:
            raise ManualError(f"{where}: {item} for {sid or sub} is already scored on line {seen[key]}")
        seen[key] = line
        out.append(score)
    return out


def check_students(scores: Iterable[Score], students: Iterable[tuple[str, str]]) -> None:
    """Every score names a student of the gradebook (``students``: (submission, student_id))."""
    students = list(students)
    names = {n for n, _ in students}
    ids = {i for _, i in students if i}
    for s in scores:
        if s.student_id and s.student_id not in ids:
            raise ManualError(f"{s.source}: no student with id {s.student_id!r} in the gradebook")
        if not s.student_id and s.submission not in names:
            raise ManualError(f"{s.source}: no submission {s.submission!r} in the gradebook")


def crossed_comments(scores: Iterable[Score], students: Iterable[tuple[str, str, str]]) -> list[str]:
    """Warnings for comments that name another student of the class (``students``: (submission,
    student_id, name); by ID, full name, or the submission's name when it has no ID): a comment is handed back word for word to the student it scores, so "GIF is
    s01's GIF" in s04's row would tell s04 about s01."""
    students = [(sub, sid, name) for sub, sid, name in students]
    out = []
    for s in scores:
        text = f" {s.comment.casefold()} "
        for sub, sid, name in students:
            if s.matches(sub, sid):
                continue
            words = (sid or (sub if len(sub) >= 3 else ""), name if len(name.split()) > 1 else "")  # a full name
            named = [w for w in words if w and
                     re.search(rf"(?<![\w@.-]){re.escape(w.casefold())}(?![\w@-])", text)]
            if named:
                out.append(f"{s.source or 'a hand score'}: the comment for {s.student_id or s.submission} names another "
                           f"student ({named[0]}); it is handed back to {s.student_id or s.submission} as written")
                break
    return out


def check_maxima(scores: Iterable[Score], maxima: dict[str, float]) -> None:
    """Every score of an item the rubric still scores by hand is within its maximum now (a new
    rubric may lower it: the score must be given again, not silently cut)."""
    for s in scores:
        top = maxima.get(s.item)
        if top is not None and s.points > top + 1e-9:
            raise ManualError(f"{s.source or 'a stored hand score'}: {s.points:g} points for {s.item} of "
                              f"{s.student_id or s.submission} is above its maximum now ({points_text(top)}): score it again "
                              "with --manual")


def merge(stored: Iterable[Score], new: Iterable[Score]) -> list[Score]:
    """``stored`` with ``new`` over it: a score for the same student and item replaces the old."""
    out: dict[tuple[Any, str], Score] = {(s.who, s.item): s for s in stored}
    for s in new:
        out[(s.who, s.item)] = s
    return list(out.values())


def to_json(scores: Iterable[Score]) -> list[dict[str, Any]]:
    return [asdict(s) for s in scores]


def from_json(data: Iterable[dict[str, Any]] | None) -> list[Score]:
    return [Score(**{k: d.get(k, "") for k in ("student_id", "submission", "item", "points", "comment", "source")})
            for d in data or []]


def apply(report: dict[str, Any], scores: Iterable[Score], submission: str, student_id: str = "") -> list[str]:
    """Put the hand scores of this student into ``report``'s manual items (in place); the ids of
    the items scored. A stored score above a new maximum is a :class:`ManualError`."""
    scored = []
    items = {i["id"]: i for i in report.get("items") or [] if i.get("manual")}
    for s in scores:
        item = items.get(s.item)
        if item is None or not s.matches(submission, student_id):
            continue
        full = float(item.get("bonus_points") or 0) if not item.get("max_points") else float(item["max_points"])
        if s.points > full + 1e-9:
            raise ManualError(f"{s.source or 'a stored hand score'}: {s.points:g} points for {s.item} of "
                              f"{student_id or submission} is above its maximum now ({points_text(full)}): score it again "
                              "with --manual")
        item.update(points=s.points, status="manual", feedback=s.comment or SCORED,
                    outcome=round(s.points / full, 6) if full else 0.0,
                    details={**(item.get("details") or {}), "scored_by_hand": True})
        scored.append(s.item)
    return scored


def stored_scores(gradebook: str | Path) -> list[Score]:
    """The hand scores kept in the sidecar of ``gradebook`` (none for a new or an old gradebook);
    an unreadable sidecar is a :class:`.book.MetaError`."""
    return from_json(read_meta(gradebook).get("manual"))


__all__ = ["COLUMNS", "COMMENT_COLUMN", "SCORED", "TEMPLATE_COLUMNS", "ManualError", "Score", "apply", "check_maxima",
           "check_students", "crossed_comments", "from_json", "merge", "read_scores", "stored_scores", "to_json"]
