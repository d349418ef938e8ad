"""The gradebook's sidecar: ``FILE.meta.json`` beside ``FILE.csv``, the maxima and the grading keys.

A CSV row says what a student earned, not what it was out of; an LMS import wants points possible
per assignment, and ``--resume`` must know whether the rows it keeps were graded with the rubric,
the scenarios and the grader of this run. Both live here, written once per batch, so the CSV stays
one row per student::

    {"format": 1,
     "assignments": {"assignment1": {"title": "...", "max": 10.0, "bonus_max": 0.0}, ...},
     "max_total": 65.0, "bonus_max_total": 5.0,
     "items": {"a3.scenario.open_field": {"assignment": "assignment3", "max": 4.0, "bonus": 0.0,
                                          "manual": false, "title": "..."}, ...},
     "keys": {"rubric": "<sha256>", "scenarios": "<sha256>", "grader": "<version + code hash>"}}

This module only reads and writes the file (no grading imports), so the export and every
``practica grades`` command can read it cheaply.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

#: the layout version of the sidecar; a reader refuses a newer one rather than misread it
FORMAT = 1


class MetaError(ValueError):
    """A sidecar that cannot be used (the message names the file)."""


def meta_path(gradebook: str | Path) -> Path:
    """``FILE.meta.json`` beside ``FILE.csv``."""
    book = Path(gradebook)
    return book.with_name(book.stem + ".meta.json")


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


__all__ = ["FORMAT", "MetaError", "meta_path", "read_meta", "write_meta"]
