"""Navigation scenarios: a world, a start, a goal and the rules of one run, in a small YAML file.

::

    name: u_trap                       # optional; default: the file's stem
    description: A U open towards the robot, the goal behind its bottom.
    world: worlds/u_trap.world.xml     # an MVSim world, relative to this YAML file
    start: [0.0, 0.0, 0.0]             # x, y (m), yaw (degrees): replaces the first vehicle's init_pose
    goal: [12.0, 0.0]                  # x, y (m), in "map"
    timeout: 60                        # simulated seconds
    tolerance: 0.4                     # success radius (m) around the goal
    seed: 3                            # optional (default 0): world expressions and sensor noise

:func:`load_scenario` validates everything and raises :class:`ScenarioError` naming the file and
the key at fault, so a typo in a student's scenario reads as what to fix, not as a traceback.
The bundled suite lives in ``practica/scenarios`` (:func:`bundled_scenarios`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

SCENARIOS_DIR = Path(__file__).resolve().parent.parent / "scenarios"
REQUIRED = ("world", "start", "goal", "timeout", "tolerance")
OPTIONAL = ("name", "description", "seed")


class ScenarioError(ValueError):
    """A scenario file that cannot be used: ``file``, ``key`` (None for the whole file), message."""

    def __init__(self, file: str | Path, key: str | None, message: str):
        self.file, self.key, self.message = str(file), key, message
        super().__init__(f"{file}: {'' if key is None else f'{key!r}: '}{message}")


@dataclass(frozen=True)
class Scenario:
    """One validated scenario. ``start`` is (x, y, yaw) with yaw in *radians* here."""

    name: str
    world: Path
    start: tuple[float, float, float]
    goal: tuple[float, float]
    timeout: float
    tolerance: float
    seed: int = 0
    description: str = ""
    path: Path | None = None

    @property
    def straight_line(self) -> float:
        """Distance from the start to the goal (m): the ideal path length."""
        return math.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1])


def _numbers(file: Path, key: str, value: Any, n: int) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ScenarioError(file, key, f"expected a list of {n} numbers, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ScenarioError(file, key, f"expected finite numbers, got {v!r}")
        out.append(float(v))
    return tuple(out)


def _positive(file: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ScenarioError(file, key, f"expected a positive number, got {value!r}")
    return float(value)


def parse_scenario(data: Any, file: str | Path) -> Scenario:
    """A :class:`Scenario` from already-parsed YAML ``data``; ``file`` anchors the world path."""
    file = Path(file)
    if not isinstance(data, dict):
        raise ScenarioError(file, None, "expected a mapping with keys " + ", ".join(REQUIRED))
    unknown = sorted(set(map(str, data)) - set(REQUIRED) - set(OPTIONAL))
    if unknown:
        raise ScenarioError(file, unknown[0], f"unknown key; valid keys: {', '.join(REQUIRED + OPTIONAL)}")
    for key in REQUIRED:
        if key not in data:
            raise ScenarioError(file, key, "missing (required keys: " + ", ".join(REQUIRED) + ")")
    world = data["world"]
    if not isinstance(world, str) or not world.strip():
        raise ScenarioError(file, "world", f"expected a path to a .world.xml file, got {world!r}")
    world_path = (file.parent / world).resolve()
    if not world_path.is_file():
        raise ScenarioError(file, "world", f"no such file {world_path} (paths are relative to the YAML file)")
    x, y, yaw_deg = _numbers(file, "start", data["start"], 3)
    goal = _numbers(file, "goal", data["goal"], 2)
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(file, "seed", f"expected a non-negative integer, got {seed!r}")
    name = data.get("name", file.name.removesuffix(".yaml").removesuffix(".yml"))
    if not isinstance(name, str) or not name:
        raise ScenarioError(file, "name", f"expected a non-empty string, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(file, "description", f"expected a string, got {description!r}")
    return Scenario(name=name, world=world_path, start=(x, y, math.radians(yaw_deg)), goal=(goal[0], goal[1]),
                    timeout=_positive(file, "timeout", data["timeout"]),
                    tolerance=_positive(file, "tolerance", data["tolerance"]),
                    seed=seed, description=description.strip(), path=file.resolve())


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate one scenario YAML file (see the module docstring for the format)."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(path, None, "no such scenario file")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ScenarioError(path, None, f"not valid YAML: {exc}") from None
    return parse_scenario(data, path)


def bundled_scenarios() -> list[Path]:
    """The suite shipped with practica, sorted by file name."""
    return sorted(SCENARIOS_DIR.glob("*.yaml"))


def resolve_scenario(name_or_path: str | Path) -> Path:
    """A scenario file path, or the bundled scenario of that name (``u_trap``)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    candidate = SCENARIOS_DIR / f"{name_or_path}.yaml"
    if candidate.is_file():
        return candidate
    names = ", ".join(s.stem for s in bundled_scenarios())
    raise ScenarioError(p, None, f"no such scenario file, nor a bundled scenario of that name ({names})")


__all__ = ["SCENARIOS_DIR", "Scenario", "ScenarioError", "bundled_scenarios", "load_scenario", "parse_scenario",
           "resolve_scenario"]
