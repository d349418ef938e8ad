"""What a grade is made of, for every assignment: graded items, the context a grade function gets,
and the declared items and node scenarios that fix the gradebook's columns.

An assignment's grade function (:attr:`practica.course.registry.Assignment.grade`) receives a
:class:`GradeContext` and returns :class:`Item` results. The context carries the declared items
(:func:`declared_items`), so a grade function fills in the columns the registry declared, and the
grader can give the same columns, at 0, to a submission whose code cannot even be imported.
"""

from __future__ import annotations

import math
import secrets
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from practica.course import registry
from practica.course.registry import Assignment, ItemSpec
from practica.nav.scenario import ScenarioError, bundled_scenarios, load_scenario

from .secret import CourseKey


class GradeError(ValueError):
    """The input cannot be graded at all (not an assignments folder, a bad zip, a bad rubric...)."""


@dataclass
class Item:
    """One graded item. ``status``: pass, partial, fail, todo, error, missing; ``bonus`` items add
    points beyond the maximum (their ``max_points`` is 0, ``bonus_points`` what they can earn)."""

    id: str
    assignment: str
    title: str
    points: float
    max_points: float
    status: str
    feedback: str
    bonus_points: float = 0.0
    details: dict[str, Any] = field(default_factory=dict)


def item_of(spec: ItemSpec, assignment: str, points: float, status: str, feedback: str,
            details: dict[str, Any] | None = None, title: str | None = None) -> Item:
    """The result of a declared item (its id, title and maximum as declared)."""
    return Item(spec.id, assignment, title or spec.title, round(float(points), 2), spec.points, status, feedback,
                bonus_points=spec.bonus, details=details or {})


def all_at_zero(assignment: Assignment, specs: list[ItemSpec], status: str, feedback: str) -> list[Item]:
    """Every declared item at 0 points with the same status and feedback (nothing could be run)."""
    return [item_of(s, assignment.key, 0.0, status, feedback) for s in specs]


# --------------------------------------------------------------------------------- scenarios
@dataclass(frozen=True)
class ScenarioRef:
    """One node scenario an assignment is graded on: its item id, its file, bonus or not, hidden
    (from ``--scenarios DIR``: its feedback never quotes the student's own text) or bundled."""

    id: str
    name: str
    path: Path
    bonus: bool = False
    hidden: bool = False

    @property
    def label(self) -> str:
        return f"hidden: {self.name}" if self.hidden else self.name


def hidden_files(hidden_dir: Path | None) -> list[Path]:
    """The hidden scenario files of ``--scenarios DIR`` (a folder without any is an error)."""
    if hidden_dir is None:
        return []
    files = sorted(hidden_dir.glob("*.yaml")) + sorted(hidden_dir.glob("*.yml"))
    if not files:
        raise GradeError(f"--scenarios {hidden_dir}: no *.yaml scenario files there")
    return files


def scenario_refs(assignment: Assignment, section: dict[str, Any], hidden_dir: Path | None,
                  warnings: list[str] | None = None) -> list[ScenarioRef]:
    """The node scenarios of ``assignment``: its bundled ones (graded, or bonus per the rubric's
    ``scenarios.graded`` / ``scenarios.bonus``: a bundled scenario in neither list is a bonus),
    then the hidden ones, named by the scenario's own ``name:`` (the one id both the run and a
    submission that cannot be imported use)."""
    if not assignment.scenarios and not assignment.hidden_scenarios:
        return []
    r = section.get("scenarios") or {}
    graded = list(r.get("graded") or [])
    suite = {p.stem: p for p in bundled_scenarios()}
    wanted = list(suite) if "*" in assignment.scenarios else list(assignment.scenarios)
    if warnings is not None:
        for name in graded + list(r.get("bonus") or []):
            if name not in suite:
                warnings.append(f"rubric names scenario {name!r}, which is not in the bundled suite "
                                f"({', '.join(suite)})")
    refs = []
    for name in wanted:
        if name not in suite:
            raise GradeError(f"{assignment.key}: declares scenario {name!r}, which is not in the bundled suite")
        refs.append(ScenarioRef(registry.item_id(assignment, "scenario", name), name, suite[name],
                                bonus=name not in graded))
    if assignment.hidden_scenarios:
        for path in hidden_files(hidden_dir):
            try:
                sc = load_scenario(path)
            except ScenarioError as exc:
                raise GradeError(f"hidden scenario: {exc}") from None
            refs.append(ScenarioRef(registry.item_id(assignment, "hidden", sc.name), sc.name, path, hidden=True))
    return refs


def scenario_items(refs: list[ScenarioRef], section: dict[str, Any]) -> list[ItemSpec]:
    """One declared item per scenario: ``scenarios.points`` each, ``scenarios.bonus_points`` for a
    bonus one (beyond the maximum)."""
    r = section.get("scenarios") or {}
    pts, bonus_pts = float(r.get("points", 0)), float(r.get("bonus_points", 0))
    return [ItemSpec(ref.id, f"Scenario {ref.label}" + (" (bonus)" if ref.bonus else ""),
                     0.0 if ref.bonus else pts, bonus_pts if ref.bonus else 0.0, check=ref) for ref in refs]


def declared_items(assignment: Assignment, rubric: dict[str, Any], hidden_dir: Path | None = None,
                   warnings: list[str] | None = None) -> list[ItemSpec]:
    """The items ``assignment`` declares for this rubric and these hidden scenarios."""
    if assignment.items is None:
        return []
    section = rubric.get(assignment.key) or {}
    refs = scenario_refs(assignment, section, hidden_dir, warnings)
    specs = list(registry.resolve(assignment.items)(section, refs))
    ids = [s.id for s in specs]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise GradeError(f"{assignment.key}: two items share an id ({', '.join(dup)}): two hidden scenarios "
                         "with the same name:?")
    return specs


def max_points(assignment: Assignment, rubric: dict[str, Any], hidden_dir: Path | None = None) -> float:
    """What ``assignment`` is worth (bonus items not counted)."""
    return round(sum(s.points for s in declared_items(assignment, rubric, hidden_dir)), 2)


def columns(rubric: dict[str, Any], hidden_dir: Path | None = None) -> list[str]:
    """The gradebook's columns the registry declares: each assignment's subtotal, then every
    declared item id, in the course's order."""
    keys, ids = [], []
    for a in registry.assignments():
        keys.append(a.key)
        ids += [s.id for s in declared_items(a, rubric, hidden_dir)]
    return keys + ids


# --------------------------------------------------------------------------------- the context
@dataclass
class GradeContext:
    """What a grade function gets: the student's files, the rubric, its declared items, how to
    run student code, and the seeds of its varied inputs."""

    assignment: Assignment
    root: Path
    rubric: dict[str, Any]
    items: list[ItemSpec]
    scenarios: list[ScenarioRef]
    progress: Callable[[str], None]
    warnings: list[str]
    key: CourseKey | None = None
    submission_sha256: str = ""
    #: the student's module, loaded in the sandbox (a RemoteModule), when the assignment has one
    module: Any = None

    @property
    def section(self) -> dict[str, Any]:
        """This assignment's section of the rubric."""
        return self.rubric.get(self.assignment.key) or {}

    def seed(self, purpose: str) -> int:
        """The seed of the varied inputs for ``purpose`` (an item id): derived from the course key
        and the submission's hash, so a regrade meets the same inputs; without a key, a fresh
        unpredictable one (the report then says no key was used)."""
        if self.key is None:
            return secrets.randbits(63)
        return self.key.seed(self.submission_sha256, purpose)

    def spec(self, item_id: str) -> ItemSpec:
        for s in self.items:
            if s.id == item_id:
                return s
        raise KeyError(f"{self.assignment.key} declares no item {item_id!r}")


# --------------------------------------------------------------------------------- JSON-safe values
def finite(value: Any) -> Any:
    """JSON-safe copy: inf / nan -> None (strict JSON has neither); numpy values to numbers and
    lists; anything else to its repr."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy arrays and scalars
        try:
            return finite(value.tolist())
        except (TypeError, ValueError):
            return repr(value)
    if value is None or isinstance(value, (str, int, bool)):
        return value
    return repr(value)


__all__ = ["GradeContext", "GradeError", "Item", "ScenarioRef", "all_at_zero", "columns", "declared_items",
           "finite", "hidden_files", "item_of", "max_points", "scenario_items", "scenario_refs"]
