"""``practica grade``: points and actionable feedback for a student's ``assignments/`` folder.

What is graded comes from the course registry (:mod:`practica.course.registry`): each registered
assignment declares its items (their ids are the gradebook's columns), the student's code file if
it has one, its node and its node scenarios, and names its grade function. This module runs them
all the same way: it reads the rubric (``rubric.yaml`` with an instructor's file merged over it),
builds each assignment's declared items, opens the student's module in the sandbox when the
assignment has one, and hands the grade function a :class:`~.items.GradeContext`. A module that
is missing or cannot be imported gets every declared item at 0, in the same columns.

The lab's three: Assignment 1 (the topic table, :mod:`.assignment1`), Assignment 2 (answers and
screenshots, :mod:`.assignment2`), Assignment 3 (the potential-fields node: behavioural checks and
scenarios, :mod:`.assignment3`). A course plugin (``--course FILE.py``) adds more.

Who computes the verdict: this process, always. Student code runs only in sandboxed children
(:mod:`.sandbox`: bubblewrap when installed, hard limits where the platform has them) and is
reached through :class:`~.remote.RemoteModule`: the checks run here and call the student's pure
functions by name on inputs chosen here (the child answers plain data, validated here), and the
student's node runs in a child connected in lockstep to a simulator that runs here
(:class:`~.remote.NodeBridge`): clock, collisions, metrics, points and feedback never leave the
grader. So a submission that patches practica, forges results, exits or hangs changes nothing but
its own items. Wall time is bounded per step, per run (``sandbox.timeout``) and per submission
(``sandbox.submission_timeout``).

Same submission, same grade: the checks' varied inputs are derived from the course key
(:mod:`.secret`) and the submission's hash; the report records the key's fingerprint.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
import textwrap
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import practica
from practica.course import registry
from practica.course.registry import Assignment
from practica.gradebook.book import points_text as _num

from . import handin, hidden
from .intake import archive
from .intake.links import project_of
from .intake.submission import SubmissionError, extract_submission, submission_sha256
from .items import (
    MANUAL_FEEDBACK,
    GradeContext,
    GradeError,
    Item,
    all_at_zero,
    counted,
    declared_items,
    finite,
    fraction,
    grader_errors,
    is_grader_error,
    manual_item,
    scenario_refs,
)
from .keys import grading_keys
from .rubric import DEFAULT_RUBRIC, load_rubric
from .sandbox.bwrap import isolation_available, isolation_status
from .sandbox.guard import own_work_items, prescan_all
from .sandbox.process import Limits, printable
from .sandbox.remote import RemoteModule
from .secret import CourseKey


@dataclass
class GradeReport:
    source: str
    items: list[Item]
    rubric: str
    practica_version: str
    manifest: dict[str, Any] | None = None
    warnings: list[str] = field(default_factory=list)
    #: how student code was isolated: "bwrap" (bubblewrap namespaces + hard limits), "none" (no
    #: bwrap here: hard limits only, or none on Windows; a warning says which and why), or "n/a"
    #: (no student code was run)
    isolation: str = "n/a"
    #: the fingerprint of the course key the varied inputs were derived from (never the key);
    #: None: no key, the inputs were drawn at random (a regrade may meet others)
    course_key: str | None = None
    #: the submission's hash (of the zip, or of a folder's files) the seeds were derived from
    sha256: str = ""
    #: each assignment's heading (``Assignment 3``), as registered when it was graded (a course
    #: plugin's assignments are registered only while grading)
    labels: dict[str, str] = field(default_factory=dict)

    #: what the grade depends on besides the submission (:mod:`.keys`): ``--resume`` compares them
    keys: dict[str, str] = field(default_factory=dict)

    @property
    def required(self) -> float:
        """The points toward the maximum (bonus items and grader errors not counted)."""
        return round(sum(i.points for i in counted(self.items) if not i.bonus), 2)

    @property
    def bonus(self) -> float:
        """The bonus points earned, counted apart: never part of the total."""
        return round(sum(i.points for i in counted(self.items) if i.bonus), 2)

    @property
    def total(self) -> float:
        """The grade: the required points, so that ``total <= max_total`` always holds."""
        return self.required

    @property
    def max_total(self) -> float:
        """The maximum of the items that count (a grader error's item is not held against anyone)."""
        return round(sum(i.max_points for i in counted(self.items)), 2)

    @property
    def bonus_max_total(self) -> float:
        return round(sum(i.bonus_points for i in counted(self.items) if i.bonus), 2)

    @property
    def grader_errors(self) -> list[dict[str, str]]:
        """The items the grader's own side could not run (:func:`.items.grader_errors`)."""
        return grader_errors([asdict(i) for i in self.items])

    def subtotals(self) -> dict[str, dict[str, float]]:
        """Per assignment: ``points`` (required) and ``max_points``; ``bonus`` and ``bonus_max``
        too for an assignment with bonus items."""
        return subtotals_of([asdict(i) for i in self.items])

    def items_of(self, assignment: str) -> list[Item]:
        return [i for i in self.items if i.assignment == assignment]

    def to_json(self) -> dict[str, Any]:
        return finite({"source": self.source, "practica_version": self.practica_version, "rubric": self.rubric,
                       "total": self.total, "max_total": self.max_total, "required": self.required,
                       "bonus": self.bonus, "bonus_max_total": self.bonus_max_total,
                       "assignments": self.subtotals(), "items": [asdict(i) for i in self.items],
                       "manifest": self.manifest, "warnings": self.warnings, "isolation": self.isolation,
                       "course_key": self.course_key, "sha256": self.sha256, "keys": self.keys,
                       "grader_errors": self.grader_errors})

    def to_table(self, width: int = 100) -> str:
        """A plain-text table: one row per item, the feedback wrapped under it."""
        lines = [f"practica grade: {self.source}", f"isolation: {self.isolation}",
                 f"course key: {self.course_key or 'none (varied inputs drawn at random: a regrade may differ)'}"]
        lines += [f"warning: {w}" for w in self.warnings]
        labels = self.labels or {a.key: a.label for a in registry.assignments()}
        for key in dict.fromkeys(i.assignment for i in self.items):
            items = self.items_of(key)
            sub = self.subtotals()[key]
            label = labels.get(key, key)
            extra = f" (+{_num(sub['bonus'])} bonus of {_num(sub['bonus_max'])})" if sub.get("bonus_max") else ""
            lines += ["", f"{label}: {_num(sub['points'])} / {_num(sub['max_points'])}{extra}", "-" * width]
            for i in items:
                pts = f"{_num(i.points)}/{_num(i.max_points)}" if not i.bonus else \
                    f"+{_num(i.points)} bonus (of {_num(i.bonus_points)})"
                lines.append(f"  {i.status.upper():8s} {pts:>10s}  {i.title}")
                for para in i.feedback.splitlines() or [""]:
                    lines += textwrap.wrap(para, width=width, initial_indent=" " * 22, subsequent_indent=" " * 24)
        lines = [printable(line) for line in lines]  # student text (A2 headings, messages) holds no escapes
        lines += [f"GRADER ERROR: {e['id']} could not be run by the grader; left out of the total and the maximum"
                  for e in self.grader_errors]
        lines += ["", f"TOTAL {_num(self.total)} / {_num(self.max_total)}"
                  + (f"   BONUS +{_num(self.bonus)} of {_num(self.bonus_max_total)} (apart from the total)"
                     if self.bonus_max_total else "")]
        return "\n".join(lines)


def _is_bonus(item: dict[str, Any]) -> bool:
    return not item.get("max_points") and bool(item.get("bonus_points"))


def subtotals_of(items: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per assignment of the report's ``items`` (JSON dicts): required ``points`` and
    ``max_points``, and ``bonus`` / ``bonus_max`` for one with bonus items."""
    out: dict[str, dict[str, float]] = {}
    for i in items:
        s = out.setdefault(i["assignment"], {"points": 0.0, "max_points": 0.0})
        if is_grader_error(i):  # counts for nothing; a bonus column stays a column
            if _is_bonus(i):
                s.setdefault("bonus", 0.0)
                s.setdefault("bonus_max", 0.0)
            continue
        if _is_bonus(i):
            s["bonus"] = round(s.get("bonus", 0.0) + float(i["points"]), 2)
            s["bonus_max"] = round(s.get("bonus_max", 0.0) + float(i["bonus_points"]), 2)
        else:
            s["points"] = round(s["points"] + float(i["points"]), 2)
            s["max_points"] = round(s["max_points"] + float(i["max_points"]), 2)
    return out


def totals_of(items: list[dict[str, Any]]) -> dict[str, float]:
    """``required`` (= ``total``), ``max_total``, ``bonus`` and ``bonus_max_total`` of JSON items
    (grader errors left out: :func:`.items.counted`)."""
    items = counted(items)
    req = round(sum(float(i["points"]) for i in items if not _is_bonus(i)), 2)
    return {"total": req, "max_total": round(sum(float(i["max_points"]) for i in items), 2), "required": req,
            "bonus": round(sum(float(i["points"]) for i in items if _is_bonus(i)), 2),
            "bonus_max_total": round(sum(float(i["bonus_points"]) for i in items if _is_bonus(i)), 2)}


def settle_outcomes(items: list[Item]) -> list[Item]:
    """Each item's outcome as the fraction its final points are of what it can earn, after every
    rule that changes points (the own-work guard zeroes items): a stored outcome then always
    agrees with the stored points, and a zeroed item keeps no measure to be rescored from."""
    for i in items:
        if i.manual:
            i.outcome, i.measure = None, None
            continue
        if (i.details or {}).get("own_work") is False:
            i.measure = None
        i.outcome = fraction(i.points, i.full)
    return items


# --------------------------------------------------------------------------------- inputs
def find_assignments_root(path: Path) -> Path:
    """``path`` itself when it holds an assignment's folder, else ``path/assignments``."""
    if (path / "assignments").is_dir():
        path = path / "assignments"
    keys = [a.key for a in registry.assignments()]
    if not any((path / k).exists() for k in keys):
        raise GradeError(f"{path} is not an assignments folder: expected {', '.join(k + '/' for k in keys)} in it "
                         "(or a repository with assignments/, or a zip from `practica submit`)")
    return path


def stage(folder: Path, dest: Path) -> Path:
    """A copy of the student's assignment folder that the sandbox may read (and nothing else); a
    folder over the one limit of a submission (:mod:`.intake.archive`) is refused, never cut short."""
    dest.mkdir(parents=True, exist_ok=True)
    total = 0
    for src in sorted(folder.rglob("*")):
        rel = src.relative_to(folder)
        if "__pycache__" in rel.parts or src.is_symlink():
            continue  # a symlink could point at the instructor's files
        target = dest / rel
        if src.is_dir():
            target.mkdir(parents=True, exist_ok=True)
        elif src.is_file():
            total += src.stat().st_size
            if total > archive.MAX_SUBMISSION_BYTES:
                raise GradeError(str(archive.too_large(folder.name, total)))
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, target)
    for p in [dest, *dest.rglob("*")]:
        mode = stat.S_IRUSR | stat.S_IWUSR | stat.S_IRGRP | stat.S_IROTH
        if p.is_dir():
            mode |= stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH
        os.chmod(p, mode)
    for p in [dest, *dest.parents]:  # the sandbox user (nobody) must reach it
        if p == Path(tempfile.gettempdir()) or p == Path("/"):
            break
        os.chmod(p, p.stat().st_mode | stat.S_IXOTH)
    return dest


@dataclass
class SandboxOptions:
    """How student code is run: isolation ("auto" or "bwrap"), hard limits and wall budgets."""

    isolation: str = "auto"
    limits: Limits | None = None
    timeouts: dict[str, float] = field(default_factory=dict)
    #: node runs of one submission side by side (:func:`.runs.default_jobs` when None)
    jobs: int | None = None
    #: how each module was isolated, as it happened ("bwrap" / "none")
    used: list[str] = field(default_factory=list)


def context(assignment: Assignment | str, root: Path, rubric: dict[str, Any], *, hidden_dir: Path | None = None,
            progress: Callable[[str], None] | None = None, warnings: list[str] | None = None,
            key: CourseKey | None = None, sha256: str = "", module: Any = None) -> GradeContext:
    """The context an assignment's grade function gets (its declared items and scenarios)."""
    a = assignment if isinstance(assignment, Assignment) else registry.get(assignment)
    warnings = [] if warnings is None else warnings
    section = rubric.get(a.key) or {}
    refs = scenario_refs(a, section, hidden_dir, warnings)
    return GradeContext(assignment=a, root=root, rubric=rubric, items=declared_items(a, rubric, hidden_dir),
                        scenarios=refs, progress=progress or (lambda _m: None), warnings=warnings, key=key,
                        submission_sha256=sha256, module=module)


def _open_module(ctx: GradeContext, module_path: Path, rel: Path, tmp: Path, sb: SandboxOptions) -> RemoteModule:
    stage_dir = stage(module_path.parent, tmp / "files")
    t = sb.timeouts
    module = RemoteModule(stage_dir / rel.name, files=stage_dir, limits=sb.limits, isolation=sb.isolation,
                          call_timeout=t.get("call", 10.0), step_timeout=t.get("step", 2.0),
                          run_timeout=t.get("run", 60.0), total_timeout=t.get("total", 240.0),
                          node=ctx.assignment.node)
    module.jobs = sb.jobs
    return module


def grade_assignment(assignment: Assignment | str, root: Path, rubric: dict[str, Any], *,
                     hidden_dir: Path | None = None, progress: Callable[[str], None] | None = None,
                     warnings: list[str] | None = None, key: CourseKey | None = None, sha256: str = "",
                     sandbox: SandboxOptions | None = None) -> list[Item]:
    """One assignment's items: its grade function on the context, its module (if it has one)
    opened in the sandbox first. A missing module, or one that cannot be imported, gets every
    declared item at 0 with the reason."""
    ctx = context(assignment, root, rubric, hidden_dir=hidden_dir, progress=progress, warnings=warnings, key=key,
                  sha256=sha256)
    a = ctx.assignment
    grade_fn = registry.resolve(a.grade) if a.grade is not None else None
    if grade_fn is None:
        return []
    return with_manual_items(ctx, _graded_items(ctx, grade_fn, root, sandbox))


def with_manual_items(ctx: GradeContext, items: list[Item]) -> list[Item]:
    """``items`` (in the grade function's order) then every declared manual item it did not
    return, at 0 and "to be scored by hand", each followed by where its parts are in the
    submission, present or missing (the registry's :attr:`~practica.course.registry.Assignment.hand_in`),
    so the instructor who scores it, and the student reading the feedback, know what was handed in."""
    got = {i.id for i in items}
    out = list(items) + [manual_item(s, ctx.assignment.key) for s in ctx.items if s.manual and s.id not in got]
    a = ctx.assignment
    if not a.hand_in:
        return out
    found = handin.survey(ctx.root, project=project_of(ctx.root), only=[a])
    prefix = registry.item_id(a, "manual", "x")[:-1]
    for item in out:
        if item.manual and item.feedback == MANUAL_FEEDBACK and item.id.startswith(prefix):
            note = handin.item_note(found, a.key, item.id[len(prefix):])
            if note:
                item.feedback = f"{MANUAL_FEEDBACK}; {note}"
    return out


def _graded_items(ctx: GradeContext, grade_fn: Callable[..., Any], root: Path,
                  sandbox: SandboxOptions | None) -> list[Item]:
    a = ctx.assignment
    if a.module is None:
        return list(grade_fn(ctx))
    sb = sandbox or SandboxOptions()
    rel_text = str(ctx.section.get("module") or a.module)
    rel = Path(rel_text)
    module_path = root / rel
    if not module_path.is_file():
        return all_at_zero(a, ctx.items, "missing", f"{rel_text} not found: keep your code at that path")
    ctx.progress(f"{a.label.lower()}: importing your module (in the sandbox)")
    with tempfile.TemporaryDirectory(prefix="practica-stage-") as tmp:
        try:
            module = _open_module(ctx, module_path, rel, Path(tmp), sb)
        except ImportError as exc:
            sb.used.append(getattr(exc, "isolation", "none"))
            return all_at_zero(a, ctx.items, "error", f"your module could not be imported: {exc}")
        sb.used.append(module.isolation)
        ctx.module = module
        try:
            return list(grade_fn(ctx))
        finally:
            module.close()


def isolation_used(used: list[str]) -> str:
    """The isolation a report states: what every sandboxed module of the grading ran under,
    ``none`` if any of them ran without isolation, ``n/a`` when no student code ran at all."""
    if not used:
        return "n/a"
    return "bwrap" if all(u == "bwrap" for u in used) else "none"


# --------------------------------------------------------------------------------- entry point
def _as_key(course_key: CourseKey | bytes | None) -> CourseKey | None:
    if course_key is None or isinstance(course_key, CourseKey):
        return course_key
    return CourseKey(bytes(course_key))


def grade(path: str | Path, *, rubric: str | Path | None = None, scenarios: str | Path | None = None,
          timeout: float | None = None, progress: Callable[[str], None] | None = None,
          verify: bool = True, require_isolation: bool = False, course_key: CourseKey | bytes | None = None,
          sha256: str | None = None, course: str | Path | None = None,
          course_source: str | None = None, jobs: int | None = None) -> GradeReport:
    """Grade an ``assignments/`` folder (or a repository containing one, or a submission zip).

    ``require_isolation``: refuse (:class:`GradeError`) unless student code can run under
    bubblewrap; otherwise a machine without it grades with hard limits only and the report says
    ``isolation: none``. ``course_key``: the key the varied inputs are derived from, with the
    submission's hash (``sha256``, computed when not given): the same submission gets the same
    grade. Without a key they are drawn at random. ``course`` (a plugin file) or
    ``course_source`` (its text): assignments added to the registry for this grading only.
    ``jobs``: how many of the submission's node runs (its scenarios and drives) go side by side,
    each with its own simulator here and its own child in the one sandbox (default
    :func:`.runs.default_jobs`: the cores this process may use, 1 in a batch's worker); the grade
    is the same for any value.
    """
    with registry.course(course, source=course_source):
        return _grade(Path(path), rubric=rubric, scenarios=scenarios, timeout=timeout,
                      progress=progress or (lambda _msg: None), verify=verify, require_isolation=require_isolation,
                      key=_as_key(course_key), sha256=sha256, jobs=jobs)


def _grade(path: Path, *, rubric: str | Path | None, scenarios: str | Path | None, timeout: float | None,
           progress: Callable[[str], None], verify: bool, require_isolation: bool, key: CourseKey | None,
           sha256: str | None, jobs: int | None = None) -> GradeReport:
    rub = load_rubric(rubric)
    sb = rub["sandbox"]
    if require_isolation and not isolation_available():
        raise GradeError("--require-isolation: bubblewrap (bwrap) is not installed or cannot create namespaces "
                         "here, so student code cannot be isolated. Install it (sudo apt-get install bubblewrap) "
                         "or grade without --require-isolation")
    hidden_dir = Path(scenarios) if scenarios else None
    hidden_bytes = hidden.travelling(hidden_dir) if hidden_dir is not None else None  # refused before any grading
    tmp: Path | None = None
    manifest = None
    warnings: list[str] = []
    hidden_tmp = Path(tempfile.mkdtemp(prefix="practica-hidden-")) if hidden_bytes is not None else None
    try:
        # graded from what travels to a batch's workers: one submission graded alone meets the same files
        run_hidden = hidden.unpack(hidden_bytes, hidden_tmp / "scenarios") if hidden_bytes is not None else None
        if path.is_file() and path.suffix.lower() == ".zip":
            tmp = Path(tempfile.mkdtemp(prefix="practica-grade-"))
            try:
                manifest = extract_submission(path, tmp, verify=verify)
            except SubmissionError as exc:
                raise GradeError(str(exc)) from None
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, NotImplementedError, RuntimeError) as exc:
                # a damaged member (bad CRC, corrupt deflate data, an encrypted or unsupported one)
                raise GradeError(f"{path}: a damaged zip ({type(exc).__name__}: {str(exc)[:200]}): make it "
                                 "again with `practica submit`") from None
            if not manifest["ok"]:
                warnings.append("MANIFEST CHECK FAILED (graded anyway with --no-verify): "
                                + "; ".join(manifest["problems"]))
            root = find_assignments_root(tmp)
        elif path.is_dir():
            root = find_assignments_root(path.resolve())
        else:
            raise GradeError(f"{path}: not a folder nor a .zip made by `practica submit`")
        digest = sha256 or submission_sha256(path)
        run_s = float(timeout or sb["timeout"])
        options = SandboxOptions(
            isolation="bwrap" if require_isolation else "auto",
            limits=Limits(memory_mb=sb.get("memory_mb"), cpu_s=int(sb.get("cpu_seconds", 300)),
                          nproc=int(sb.get("processes", 64)), fsize_mb=int(sb.get("file_size_mb", 64))),
            timeouts={"run": run_s, "step": float(sb.get("step_timeout", 2.0)),
                      "call": float(sb.get("call_timeout", 10.0)),
                      "total": float(sb.get("submission_timeout", 240.0))}, jobs=jobs)
        items: list[Item] = []
        for a in registry.assignments():
            progress(a.label.lower())
            items += grade_assignment(a, root, rub, hidden_dir=run_hidden, progress=progress, warnings=warnings,
                                      key=key, sha256=digest, sandbox=options)
        items = settle_outcomes(own_work_items(items))  # a piece that used guarded code (practica.nav, practica.viz, the instructor's) earns nothing
        if run_hidden is not None:  # a hidden file by its path in the folder: the same on every machine
            for i in items:
                for copy in {str(run_hidden), os.path.realpath(run_hidden)}:
                    i.feedback = i.feedback.replace(copy + os.sep, "")
        warnings += prescan_all(root, (f for a in registry.assignments() for f in a.code_files))
        isolation = isolation_used(options.used)
        if isolation == "none":  # why, from the same probe that chose it (sandbox.isolation_status)
            warnings.append(f"isolation: {isolation_status('none')}")
        return GradeReport(source=str(path), items=items, rubric=str(rubric or DEFAULT_RUBRIC),
                           practica_version=practica.__version__, manifest=manifest, warnings=warnings,
                           isolation=isolation, course_key=key.fingerprint if key else None, sha256=digest,
                           labels={a.key: a.label for a in registry.assignments()},
                           keys=grading_keys(rub, hidden_dir))
    finally:
        for t in (tmp, hidden_tmp):
            if t is not None:
                shutil.rmtree(t, ignore_errors=True)


__all__ = ["GradeError", "GradeReport", "Item", "SandboxOptions", "context", "find_assignments_root", "grade",
           "grade_assignment", "settle_outcomes", "stage", "subtotals_of", "totals_of", "with_manual_items"]
