"""The grading rubric: ``rubric.yaml`` next to this file, with an instructor's file merged over it.

Merging key by key (not replacing the whole file) lets an instructor change one number without
copying the rest, and keeps new defaults flowing into old override files.

Its sections are the registered assignments (:mod:`practica.course.registry`: the lab's three
keep their defaults in ``rubric.yaml``, an assignment added by a course plugin brings its own,
:attr:`~practica.course.registry.Assignment.rubric`), plus ``sandbox`` and ``version``. A section
that names no registered assignment is refused with the names of those that are.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from practica.course import registry

#: top-level sections that are not an assignment's
GENERAL_SECTIONS = ("version", "sandbox")
DEFAULT_RUBRIC = Path(__file__).with_name("rubric.yaml")


class RubricError(ValueError):
    """A rubric file that cannot be used; the message names the file and the key."""


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``base`` updated with ``override``: mappings merged recursively, everything else replaced."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _check_keys(base: dict[str, Any], override: dict[str, Any], file: Path, where: str = "") -> None:
    """An unknown key is almost always a typo that would silently change nothing: refuse it."""
    for key, value in override.items():
        if key not in base:
            valid = ", ".join(sorted(base))
            raise RubricError(f"{file}: unknown key {where}{key!r}; valid here: {valid}")
        if isinstance(value, dict) and isinstance(base[key], dict) and base[key]:
            _check_keys(base[key], value, file, f"{where}{key}.")


def default_rubric() -> dict[str, Any]:
    """``rubric.yaml`` with the defaults of every registered assignment it has no section for, and
    without the sections of assignments that are not registered."""
    bundled = yaml.safe_load(DEFAULT_RUBRIC.read_text(encoding="utf-8"))
    rubric = {k: v for k, v in bundled.items() if k in GENERAL_SECTIONS}
    for a in registry.assignments():
        rubric[a.key] = deep_merge(copy.deepcopy(a.rubric), bundled.get(a.key) or {})
        rubric[a.key].setdefault("manual", [])  # items scored by hand (practica.grading.items.manual_items)
    return rubric


def _check_sections(override: dict[str, Any], file: Path) -> None:
    sections = [a.key for a in registry.assignments()]
    for key in override:
        if key not in sections and key not in GENERAL_SECTIONS:
            raise RubricError(f"{file}: unknown section {key!r}: not a registered assignment (registered: "
                              f"{', '.join(sections) or 'none'}; other sections: {', '.join(GENERAL_SECTIONS)})")


def load_rubric(path: str | Path | None = None) -> dict[str, Any]:
    """The default rubric (:func:`default_rubric`), or the default with ``path`` merged over it."""
    rubric = default_rubric()
    if path is None:
        return rubric
    path = Path(path)
    if not path.is_file():
        raise RubricError(f"{path}: no such rubric file")
    try:
        override = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise RubricError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(override, dict):
        raise RubricError(f"{path}: expected a mapping like the default rubric ({DEFAULT_RUBRIC})")
    _check_sections(override, path)
    _check_keys(rubric, override, path)
    return deep_merge(rubric, override)


__all__ = ["DEFAULT_RUBRIC", "GENERAL_SECTIONS", "RubricError", "deep_merge", "default_rubric", "load_rubric"]
