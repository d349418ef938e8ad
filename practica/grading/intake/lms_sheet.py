"""The LMS's own list of a class beside its download: who each LMS id is, and when each handed in.

A download names a student by the LMS's own number, not by the course's student ID (Moodle: the
participant number of the assignment, Canvas: its user id; :mod:`.lms`), so the mapping comes from
the LMS's spreadsheet of the same assignment, given with ``--lms-sheet FILE.csv``:

- **Moodle**: the *grading worksheet* (the assignment's *Submissions* page, *Download grading
  worksheet*; its *Offline grading worksheet* feedback type must be on). Columns, as
  ``mod/assign/gradingtable.php`` writes them: ``Identifier`` (``Participant 12``: the number of
  the download's folder names), ``Full name``, the user identity fields the site shows
  (``Email address``, ``ID number``...), ``Status``, ..., ``Last modified (submission)``: the time
  the LMS recorded, in the downloading teacher's time zone and Moodle's date format (``Friday, 14
  March 2025, 11:59 PM``; read in the deadline's ``timezone``). English headers only.
- **Canvas**: the Gradebook's *Export* (CSV): ``Student`` (``Lee, Ann``), ``ID`` (the user id of the
  download's file names), ``SIS User ID``, ``SIS Login ID``, ``Section``, then the assignments
  (the ``Points Possible`` row is skipped). It records no submission time.

Each row becomes a :class:`SheetRow`: the LMS id, the name, the email, the course's student ID
(Moodle's ``ID number``, Canvas's ``SIS User ID``) when the LMS has one, and the time.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from datetime import timezone, tzinfo
from pathlib import Path

from practica.gradebook import csvsafe

from ..deadline import iso, parse_time


class SheetError(ValueError):
    """A sheet that cannot be read (the message names the file and the line)."""


@dataclass(frozen=True)
class SheetRow:
    lms_id: str
    name: str = ""
    email: str = ""
    student_id: str = ""
    submitted_at: str = ""  # ISO 8601 UTC, "" when the LMS recorded none
    source: str = ""  # "FILE line N"


#: the columns each LMS's sheet must have, and those read when there
MOODLE_NEEDS = ("Identifier", "Full name")
CANVAS_NEEDS = ("Student", "ID")
_PARTICIPANT = re.compile(r"(\d+)\s*$")


def sheet_kind(header: list[str]) -> str | None:
    """``moodle``, ``canvas`` or None, from a CSV's header."""
    if all(c in header for c in MOODLE_NEEDS):
        return "moodle"
    if all(c in header for c in CANVAS_NEEDS):
        return "canvas"
    return None


def read_sheet(path: str | Path, lms: str, tz: tzinfo = timezone.utc, warnings: list[str] | None = None
               ) -> dict[str, SheetRow]:
    """The rows of ``lms``'s sheet at ``path`` by LMS id. A time that cannot be read is a warning
    (the submission then has none from the LMS), never a guess."""
    p = Path(path)
    warnings = [] if warnings is None else warnings
    if not p.is_file():
        raise SheetError(f"--lms-sheet {p}: no such file")
    try:
        header, rows = csvsafe.read_dicts(p)
    except csvsafe.UnreadableCSV as exc:
        raise SheetError(f"--lms-sheet {p}: not a readable CSV ({exc})") from None
    kind = sheet_kind(header)
    if kind != lms:
        needs = MOODLE_NEEDS if lms == "moodle" else CANVAS_NEEDS
        what = ("Moodle's grading worksheet (Submissions > Download grading worksheet)" if lms == "moodle" else
                "Canvas's Gradebook export (Grades > Export > CSV)")
        raise SheetError(f"--lms-sheet {p} line 1: not {what}: expected the columns {', '.join(needs)} (found "
                         f"{', '.join(header) or 'none'}{'; it is a ' + kind + ' sheet' if kind else ''})")
    out: dict[str, SheetRow] = {}
    for line, raw in enumerate(rows, start=2):
        row = {(k or "").strip(): (v or "").strip() for k, v in raw.items() if k is not None}
        where = f"{p} line {line}"
        if lms == "moodle":
            m = _PARTICIPANT.search(row.get("Identifier", ""))
            if not m:
                continue
            when = row.get("Last modified (submission)", "")
            at = ""
            if when and when != "-":
                try:
                    at = iso(parse_time(when, tz))
                except ValueError:
                    warnings.append(f"{where}: 'Last modified (submission)' {when!r} is not a time practica reads "
                                    "(Moodle's English date format, or ISO 8601): no LMS time for this student")
            out[m.group(1)] = SheetRow(m.group(1), row.get("Full name", ""), row.get("Email address", ""),
                                       row.get("ID number", ""), at, where)
        else:
            uid = row.get("ID", "")
            if not uid.isdigit() or row.get("Student", "").strip().casefold() == "points possible":
                continue
            out[uid] = SheetRow(uid, row.get("Student", ""), row.get("SIS Login ID", ""), row.get("SIS User ID", ""),
                                "", where)
    return out


__all__ = ["CANVAS_NEEDS", "MOODLE_NEEDS", "SheetError", "SheetRow", "read_sheet", "sheet_kind"]
