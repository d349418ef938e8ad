"""The grading rubric: ``rubric.yaml`` next to this file, with an instructor's file merged over it.

Merging key by key (not replacing the whole file) lets an instructor change one number without
copying the rest, and keeps new defaults flowing into old override files.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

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


def load_rubric(path: str | Path | None = None) -> dict[str, Any]:
    """The default rubric, or the default with ``path`` merged over it."""
    rubric = yaml.safe_load(DEFAULT_RUBRIC.read_text(encoding="utf-8"))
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
    _check_keys(rubric, override, path)
    return deep_merge(rubric, override)


__all__ = ["DEFAULT_RUBRIC", "RubricError", "deep_merge", "load_rubric"]
