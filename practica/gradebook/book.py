"""The gradebook's files: what ``practica grade --gradebook FILE.csv`` writes and every ``practica grades``
command reads, in one place (written, read and named here only).

- ``FILE.csv``: one row per submission (:func:`write_gradebook`, :func:`read_gradebook`). The
  columns: :data:`FIXED_COLUMNS` (``submission``, its ``student_id`` and ``name``, its ``sha256``,
  ``required`` = ``total``, ``bonus``, ``max_total``), then the declared ones (each assignment's
  points, ``<assignment>_bonus`` for one with bonus items, each item's points: the registry's
  order), then any item a row has beyond them, then :data:`DEADLINE_COLUMNS` when a row has one
  (``submitted_at``; ``late_days`` and ``penalty`` under a deadline: ``total`` is then the points
  earned less the penalty, ``required`` the points earned), then :data:`SIMILARITY_COLUMNS`,
  :data:`INSECURE_COLUMN` when a row has it, and ``error`` (empty unless the submission could not be
  graded). Points are written by :func:`points_text`; every cell goes through :mod:`.csvsafe`;
- ``FILE.meta.json``, the sidecar (:func:`write_meta`, :func:`read_meta`): what a row does not say.
  The maxima per assignment and item, the grading keys ``--resume`` compares, the hand scores, and
  the merged rubric the batch graded with (what ``practica grades rescore`` compares a new one
  with)::

    {"format": 1,
     "assignments": {"assignment1": {"title": "...", "label": "...", "max": 10.0, "bonus_max": 0.0}, ...},
     "max_total": 65.0, "bonus_max_total": 5.0,
     "items": {"a3.scenario.open_field": {"assignment": "assignment3", "max": 4.0, "bonus": 0.0,
                                          "manual": false, "title": "..."}, ...},
     "keys": {"rubric": "<sha256>", "scenarios": "<sha256>", "grader": "<version + code hash>"},
     "manual": [...], "rubric": {...}}

- ``FILE_reports/NAME.json`` (:func:`reports_dir`): each submission's report, the instructor's;
- ``FILE_feedback/NAME.md``, ``NAME.txt`` and ``NAME.json`` (:func:`feedback_dir`): what is handed
  back (Markdown, the same as plain text for an LMS comment box, and data);
- ``FILE.similarity.csv`` and ``FILE.similarity.html`` (:func:`similarity_csv`,
  :func:`similarity_html`): the similarity pass's pairs (:mod:`.pairs`) and their matched code;
- ``FILE.report.html`` (:func:`class_report`): the class at a glance (:mod:`.classreport`).

Every file is named after its gradebook, so two gradebooks in one folder never overwrite each
other's.

Nothing here grades or knows a rubric: the grading (:mod:`practica.grading`) computes what goes in,
and the ``practica grades`` commands read it back cheaply, without running student code.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from . import csvsafe

#: ``required``: the points toward ``max_total`` (= ``total``); ``bonus``: earned beyond it, apart
FIXED_COLUMNS = ("submission", "student_id", "name", "sha256", "required", "bonus", "total", "max_total")
#: when each submission came in (``submitted_at``, UTC: the LMS's record, else the zip manifest's
#: claim) and, under a deadline (:mod:`practica.grading.deadline`), what lateness cost it
DEADLINE_COLUMNS = ("submitted_at", "late_days", "penalty")
#: written by the similarity pass after the grading (:func:`practica.grading.handback.feedback.batch_pass`)
SIMILARITY_COLUMNS = ("closest_match", "similarity")
#: a row graded on an open cluster (``--insecure-cluster``) has its address here
INSECURE_COLUMN = "insecure_cluster"
#: the layout version of the sidecar; a reader refuses a newer one rather than misread it
FORMAT = 1


class GradebookError(ValueError):
    """A gradebook file that cannot be used (the message names the file and what to do)."""


class MetaError(GradebookError):
    """A sidecar that cannot be used (the message names the file)."""


# --------------------------------------------------------------------------------- points
def points_text(x: Any) -> str:
    """Points as every file and table of practica spells them: at most two decimals, no trailing
    zeros (``7.5``, ``12``, ``0.33``); "" for what is not a number (an empty cell, NaN)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return ""
    return f"{v:.2f}".rstrip("0").rstrip(".") if v == v else ""


def bonus_column(assignment_key: str) -> str:
    """The gradebook column of an assignment's bonus points (``assignment3_bonus``)."""
    return f"{assignment_key}_bonus"


def points_columns(report: dict[str, Any]) -> dict[str, Any]:
    """A report's points as gradebook cells: ``required`` (= ``total``), ``bonus``, ``max_total``,
    each assignment's required points and ``<assignment>_bonus``, and each item's points."""
    cells: dict[str, Any] = {k: report[k] for k in ("required", "bonus", "total", "max_total") if k in report}
    for a, sub in (report.get("assignments") or {}).items():
        cells[a] = sub["points"]
        if "bonus_max" in sub:
            cells[bonus_column(a)] = sub.get("bonus", 0.0)
    for item in report["items"]:
        cells[item["id"]] = item["points"]
    when = report.get("submission_time") or {}
    if when.get("at"):
        cells["submitted_at"] = when["at"]
    late = report.get("deadline")
    if isinstance(late, dict):
        cells["late_days"] = int(late.get("late_days") or 0)
        cells["penalty"] = float(late.get("penalty") or 0.0)
    return cells


def student_id_of(report: dict[str, Any], row: dict[str, Any] | None = None) -> str:
    """The student id a row or its report carries ("" when the zip has none). The batch's own
    ``student`` entry wins over the manifest's: an ID the batch refused
    (:func:`.roster.refusal`) is not taken back from the manifest."""
    sid = (row or {}).get("student_id")
    if sid:
        return str(sid)
    if isinstance(report.get("student"), dict):
        return str(report["student"].get("id") or "")
    return str(((report.get("manifest") or {}).get("student") or {}).get("id") or "")


# --------------------------------------------------------------------------------- the CSV
def columns_of(rows: Iterable[dict[str, Any]], declared: Sequence[str] = ()) -> list[str]:
    """The fixed columns, the declared ones (assignments, then items), then any item a row has
    beyond them (Assignment 2's questions follow the student's own headings), then the
    similarity pass's columns, the open cluster's marker, and ``error``."""
    rows = list(rows)
    extra: list[str] = []
    seen = set(FIXED_COLUMNS) | set(declared) | set(SIMILARITY_COLUMNS) | set(DEADLINE_COLUMNS) | {"error"}
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                extra.append(k)
    marker = [INSECURE_COLUMN] if INSECURE_COLUMN in extra else []
    extra = [k for k in extra if k != INSECURE_COLUMN]
    late = [c for c in DEADLINE_COLUMNS if any(c in r for r in rows)]
    return [*FIXED_COLUMNS, *declared, *extra, *late, *SIMILARITY_COLUMNS, *marker, "error"]


def _cell(v: Any) -> Any:
    return points_text(v) if isinstance(v, float) else v


def write_gradebook(path: Path, rows: Sequence[dict[str, Any]], declared: Sequence[str] = ()) -> None:
    """Write the CSV atomically (a reader never sees half a file; an interrupted run keeps the last)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csvsafe.DictWriter(f, fieldnames=columns_of(rows, declared), restval="", extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(v) for k, v in r.items()})
    os.replace(tmp, path)


def read_table(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """The gradebook's header and rows (([], []) when there is no such file). A CSV that is not a
    gradebook is a :class:`GradebookError`: nothing reads it as one, nothing overwrites it. A byte
    order mark (a spreadsheet's save) is read past."""
    path = Path(path)
    if not path.is_file():
        return [], []
    with open(path, newline="", encoding="utf-8-sig") as f:
        reader = csvsafe.DictReader(f)
        rows = list(reader)
        header = list(reader.fieldnames or [])
    if header and not {"submission", "sha256"} <= set(header):
        raise GradebookError(f"{path}: not a practica gradebook (no submission / sha256 columns); refusing to "
                             "use or overwrite it")
    return header, rows


def read_gradebook(path: Path) -> list[dict[str, str]]:
    """The gradebook's rows (:func:`read_table`; [] when there is no such file)."""
    return read_table(path)[1]


# --------------------------------------------------------------------------------- beside it
def _beside(gradebook: str | Path, suffix: str) -> Path:
    """``FILE<suffix>`` beside ``FILE.csv``: every file of a gradebook is named after it."""
    book = Path(gradebook)
    return book.with_name(book.stem + suffix)


def reports_dir(gradebook: str | Path) -> Path:
    """``FILE_reports/`` beside ``FILE.csv``: each submission's JSON report."""
    return _beside(gradebook, "_reports")


def feedback_dir(gradebook: str | Path) -> Path:
    """``FILE_feedback/`` beside ``FILE.csv``: what is handed back to each student."""
    return _beside(gradebook, "_feedback")


def similarity_csv(gradebook: str | Path) -> Path:
    """``FILE.similarity.csv`` beside ``FILE.csv``: every pair the similarity pass scored above its floor."""
    return _beside(gradebook, ".similarity.csv")


def similarity_html(gradebook: str | Path) -> Path:
    """``FILE.similarity.html`` beside ``FILE.csv``: the groups and pairs, their matched code side by side."""
    return _beside(gradebook, ".similarity.html")


def class_report(gradebook: str | Path) -> Path:
    """``FILE.report.html`` beside ``FILE.csv``: the class report (``practica grades report``)."""
    return _beside(gradebook, ".report.html")


def meta_path(gradebook: str | Path) -> Path:
    """``FILE.meta.json`` beside ``FILE.csv``."""
    return _beside(gradebook, ".meta.json")


def write_meta(gradebook: str | Path, meta: dict[str, Any]) -> Path:
    """Write the sidecar of ``gradebook`` atomically (``format`` added); its path."""
    path = meta_path(gradebook)
    data = {"format": FORMAT, **{k: v for k, v in meta.items() if k != "format"}}
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path


def read_meta(gradebook: str | Path) -> dict[str, Any]:
    """The sidecar of ``gradebook`` (``{}`` when there is none: a gradebook of an older practica).

    A sidecar that is not JSON, or of a newer format, is a :class:`MetaError` naming the file."""
    path = meta_path(gradebook)
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise MetaError(f"{path}: not a readable gradebook sidecar ({exc})") from None
    if not isinstance(data, dict):
        raise MetaError(f"{path}: not a gradebook sidecar (expected a JSON object)")
    if int(data.get("format", 0)) > FORMAT:
        raise MetaError(f"{path}: written by a newer practica (format {data.get('format')}); upgrade practica")
    return data


def manual_maxima(meta: dict[str, Any]) -> dict[str, float]:
    """Each manual item's id and what it can earn, from a sidecar."""
    return {k: float(v["max"] or v.get("bonus") or 0.0) for k, v in (meta.get("items") or {}).items()
            if v.get("manual")}


__all__ = ["DEADLINE_COLUMNS", "FIXED_COLUMNS", "FORMAT", "INSECURE_COLUMN", "SIMILARITY_COLUMNS", "GradebookError",
           "MetaError", "bonus_column", "class_report", "columns_of", "feedback_dir", "manual_maxima", "meta_path",
           "points_columns", "points_text", "read_gradebook", "read_meta", "read_table", "reports_dir",
           "similarity_csv", "similarity_html", "student_id_of", "write_gradebook", "write_meta"]
