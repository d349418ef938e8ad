"""The MVSim worlds bundled with practica (BSD-3, see ``mvsim/LICENSE``) and how to find them.

``resolve_world("mvsim_slam")`` gives the path of a bundled tutorial world; a path to any world
file on disk works too, so notebooks can say either.
"""

from __future__ import annotations

from pathlib import Path

from .errors import WorldFileError, WorldWarning

BUNDLED_DIR = Path(__file__).resolve().parent / "mvsim"
TUTORIAL_DIR = BUNDLED_DIR / "mvsim_tutorial"
WORLD_SUFFIX = ".world.xml"


class WorldNotFoundError(WorldFileError):
    """Neither an existing file nor the name of a bundled world."""

    def __init__(self, name: str | Path, message: str):
        super().__init__(name, None, None, message)


def list_worlds() -> list[str]:
    """Names of the bundled tutorial worlds (``mvsim_slam``, ``demo_1robot``...), sorted."""
    return sorted(p.name[: -len(WORLD_SUFFIX)] for p in TUTORIAL_DIR.glob("*" + WORLD_SUFFIX))


def resolve_world(name_or_path: str | Path) -> Path:
    """An existing world file path, or the bundled world called so (with or without .world.xml)."""
    p = Path(name_or_path).expanduser()
    if p.is_file():
        return p.resolve()
    name = str(name_or_path)
    if name.endswith(WORLD_SUFFIX):
        name = name[: -len(WORLD_SUFFIX)]
    if "/" not in name and "\\" not in name:
        candidate = TUTORIAL_DIR / (name + WORLD_SUFFIX)
        if candidate.is_file():
            return candidate
    raise WorldNotFoundError(
        name_or_path,
        "no such world file, and no bundled world of that name; bundled worlds: "
        + ", ".join(list_worlds()),
    )


__all__ = ["BUNDLED_DIR", "TUTORIAL_DIR", "WorldFileError", "WorldNotFoundError", "WorldWarning",
           "list_worlds", "resolve_world"]
