"""The gradebook's sidecar ``FILE.meta.json`` (maxima per assignment and item, grading keys): the reader.

The batch writes the sidecar beside ``FILE.csv`` (its full writer lives with the points columns);
this minimal reader is what the LMS export needs: ``read_meta(gradebook)`` gives the sidecar as a
dict, ``{}`` when there is none (a gradebook of an older practica), and refuses one that is not
JSON or is of a newer format (:class:`MetaError`, naming the file).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

#: the layout version this practica reads
FORMAT = 1


class MetaError(ValueError):
    """A sidecar that cannot be used (the message names the file)."""


def meta_path(gradebook: str | Path) -> Path:
    """``FILE.meta.json`` beside ``FILE.csv``."""
    book = Path(gradebook)
    return book.with_name(book.stem + ".meta.json")


def read_meta(gradebook: str | Path) -> dict[str, Any]:
    """The sidecar of ``gradebook``, or ``{}`` when there is none."""
    path = meta_path(gradebook)
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise MetaError(f"{path}: not a readable gradebook sidecar ({exc})") from None
    if not isinstance(data, dict):
        raise MetaError(f"{path}: not a gradebook sidecar (expected a JSON object)")
    if int(data.get("format", 0) or 0) > FORMAT:
        raise MetaError(f"{path}: written by a newer practica (format {data.get('format')}); upgrade practica")
    return data


__all__ = ["FORMAT", "MetaError", "meta_path", "read_meta"]
