"""Per-student extensions of a deadline: the CSV a rubric's ``deadline.extensions`` names.

One row per student who was given more time::

    student_id,days,until,reason
    s1234,2,,medical certificate
    s5678,,2025-03-21 12:00,exchange semester

``days``: days added to the due date (a number: ``1.5`` is a day and a half); ``until``: a new
due date instead (ISO 8601, in the deadline's time zone unless it carries its own offset). One of
the two per row. ``reason`` is for the instructor's records only (it is never handed back). IDs
are matched as the roster matches them (:func:`.roster.id_key`: case and surrounding spaces
ignored). A mistake (an unknown column, both or neither of ``days`` and ``until``, a student twice)
is an :class:`ExtensionError` naming the file and the line: a typo would silently charge a
student who was given an extension.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from . import csvsafe
from .roster import id_key

COLUMNS = ("student_id", "days", "until", "reason")


class ExtensionError(ValueError):
    """An extensions file that cannot be used (the message names the file and the line)."""


@dataclass(frozen=True)
class Extension:
    """More time for one student: ``days`` more, or a new due date ``until`` (text, as written)."""

    student_id: str
    days: float | None = None
    until: str = ""
    reason: str = ""
    source: str = ""  # "FILE line N"


def read_extensions(path: str | Path) -> dict[str, Extension]:
    """The extensions of ``path`` by student (:func:`.roster.id_key`)."""
    path = Path(path)
    if not path.is_file():
        raise ExtensionError(f"deadline.extensions {path}: no such file (a CSV: {','.join(COLUMNS)})")
    try:
        header, rows = csvsafe.read_dicts(path)
    except csvsafe.UnreadableCSV as exc:
        raise ExtensionError(f"{path}: not a readable CSV ({exc})") from None
    unknown = [h for h in header if h not in COLUMNS]
    if "student_id" not in header or unknown or not {"days", "until"} & set(header):
        raise ExtensionError(f"{path} line 1: expected the columns {','.join(COLUMNS)} (days or until, or both; got "
                             f"{','.join(header) or 'none'})")
    out: dict[str, Extension] = {}
    for line, raw in enumerate(rows, start=2):
        row = {(k or "").strip(): (v or "").strip() for k, v in raw.items() if k is not None}
        where = f"{path} line {line}"
        if not any(row.values()):
            continue
        sid = row.get("student_id", "")
        if not sid:
            raise ExtensionError(f"{where}: no student_id")
        days_text, until = row.get("days", ""), row.get("until", "")
        if bool(days_text) == bool(until):
            raise ExtensionError(f"{where}: give days (more days) or until (a new due date) for {sid}, one of them")
        days = None
        if days_text:
            try:
                days = float(days_text)
            except ValueError:
                raise ExtensionError(f"{where}: days {days_text!r} is not a number") from None
            if not math.isfinite(days) or days < 0:
                raise ExtensionError(f"{where}: days {days_text!r}: give a number of days, 0 or more")
        key = id_key(sid)
        if key in out:
            raise ExtensionError(f"{where}: {sid} has an extension already ({out[key].source})")
        out[key] = Extension(sid, days, until, row.get("reason", ""), where)
    return out


__all__ = ["COLUMNS", "Extension", "ExtensionError", "read_extensions"]
