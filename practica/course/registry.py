"""The one registry of assignments: each assignment of the course declared once, as data.

Everything that needs to know "which assignments are there, what does a student hand in for each,
what is it generated from, what does the student release carry" reads it here, never from its own
list: the grader and its rubric validation, the batch gradebook's columns, ``practica release``,
the similarity pass and the feedback files. Adding an assignment is one :func:`register` call.

This module holds only declarations (no grading code), so that every layer may import it.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Assignment:
    """One assignment of the course.

    ``key`` is the folder under ``assignments/`` and the rubric's section (``assignment3``);
    ``prefix`` starts every item id of its gradebook columns (``a3``). ``student_files`` are what
    the student fills in, relative to ``assignments/``. ``sources`` maps a student file to the
    instructor source it is generated from (solution regions marked ``# BEGIN SOLUTION`` /
    ``# END SOLUTION``), relative to the repository root; a student file not in ``sources`` is
    released as it is. ``release`` lists repository paths the student release carries for this
    assignment even where a course-wide exclusion would leave them out (every release carries
    the tracked files minus the instructor-only ones: ``practica.course.release``);
    ``graded_functions`` are the functions the student writes (in a release each may only raise
    NotImplementedError) and ``instructor_only`` further paths (globs) that never ship. ``code_files`` are
    the student files that hold code (compared by the similarity pass; answers in prose and
    tables are not). ``extra`` is free for what one assignment alone needs (items, checks,
    scenarios: see the grader).
    """

    key: str
    prefix: str
    title: str
    student_files: tuple[str, ...]
    sources: dict[str, str] = field(default_factory=dict)
    release: tuple[str, ...] = ()
    code_files: tuple[str, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)
    # --- the student release (practica.course.release) -------------------------------------
    #: functions the student writes: in the release each must only raise NotImplementedError
    graded_functions: tuple[str, ...] = ()
    #: further instructor-only paths (globs, relative to the repository), e.g. hidden scenarios
    instructor_only: tuple[str, ...] = ()


_REGISTRY: dict[str, Assignment] = {}


def register(assignment: Assignment, *, replace: bool = False) -> Assignment:
    """Add ``assignment`` to the course (``replace=True`` to redefine one, e.g. in tests)."""
    if assignment.key in _REGISTRY and not replace:
        raise ValueError(f"assignment {assignment.key!r} is registered already")
    if any(a.prefix == assignment.prefix and a.key != assignment.key for a in _REGISTRY.values()):
        raise ValueError(f"item prefix {assignment.prefix!r} is used by another assignment")
    _REGISTRY[assignment.key] = assignment
    return assignment


def unregister(key: str) -> None:
    """Remove an assignment (tests that register a toy one clean up with this)."""
    _REGISTRY.pop(key, None)


def get(key: str) -> Assignment:
    """The assignment registered under ``key``; KeyError names the ones there are."""
    try:
        return _REGISTRY[key]
    except KeyError:
        raise KeyError(f"no assignment {key!r}; registered: {', '.join(_REGISTRY) or 'none'}") from None


def assignments() -> Iterator[Assignment]:
    """Every registered assignment, in the order they were registered (the course's order)."""
    return iter(list(_REGISTRY.values()))


def item_id(assignment: Assignment | str, *parts: str) -> str:
    """The one way to make an item id (a gradebook column): ``a3.check.heading`` from
    (``assignment3``, ``check``, ``heading``). Every part is stripped of dots and spaces so that a
    name read from a file cannot split or merge columns."""
    a = assignment if isinstance(assignment, Assignment) else get(assignment)
    clean = [str(p).strip().replace(".", "_").replace(" ", "_") for p in parts]
    if not clean or any(not p for p in clean):
        raise ValueError(f"an item id needs non-empty parts, got {parts!r}")
    return ".".join([a.prefix, *clean])


# ------------------------------------------------------------------------------- the lab's three
register(Assignment(
    key="assignment1", prefix="a1", title="Analysing topics",
    student_files=("assignment1/answers.yaml",),
))
register(Assignment(
    key="assignment2", prefix="a2", title="Commanding the robot by hand",
    student_files=("assignment2/answers.md",),
))
register(Assignment(
    key="assignment3", prefix="a3", title="Potential-fields reactive navigation",
    student_files=("assignment3/potential_fields_nav.py", "assignment3/README.md"),
    sources={"assignment3/potential_fields_nav.py": "instructor/solutions/assignment3/potential_fields_nav.py"},
    code_files=("assignment3/potential_fields_nav.py",),
    graded_functions=("laser_to_world_points", "obstacle_points_from_scan", "attractive_force",
                      "repulsive_force", "force_to_twist"),
))

__all__ = ["Assignment", "assignments", "get", "item_id", "register", "unregister"]
