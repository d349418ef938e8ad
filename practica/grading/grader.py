"""``practica grade``: points and actionable feedback for a student's ``assignments/`` folder.

What is graded, and how (the numbers are in ``rubric.yaml``):

- **Assignment 1** (topics of ``demo_1robot``): the student's ``answers.yaml`` table against the
  graph the simulator backend builds for that world (``practica.checks.assignment1``); points in
  proportion to the topics whose row is entirely right, less a little per invented topic.
- **Assignment 2** (manual control): each question answered, and the screenshots the prompt asks
  for attached (``practica.grading.assignment2``): small points, the content is for a human.
- **Assignment 3** (potential fields): every behavioural check (``practica.checks.assignment3``:
  the ten classic bugs and three drives), then the student's node on the bundled scenario suite
  (``practica.nav.runner``) and on any hidden scenarios in ``--scenarios DIR``. Scenarios the
  textbook method cannot solve (U-trap, narrow passages) are bonus points beyond the maximum.
  Scenario points go only to a node that steers toward free goals beside the robot
  (:func:`_steering_gate`): several scenarios put the goal straight ahead of the start, where a
  robot driving blind arrives by geometry. A hidden scenario's feedback never quotes the
  student's own text (:func:`_scenario_feedback`).

Who computes the verdict: this process, always. Student code runs only in sandboxed children
(:mod:`.sandbox`: bubblewrap when installed, hard limits always) and is reached through
:class:`~.remote.RemoteModule`: the checks run here and call the student's pure functions by
name on inputs chosen here (the child answers plain data, validated here), and the student's node
runs in a child connected in lockstep to a simulator that runs here (:class:`~.remote.NodeBridge`):
clock, collisions, metrics, points and feedback never leave the grader. So a submission that
patches practica, forges results, exits or hangs changes nothing but its own items, and an
endless loop in a callback costs seconds (a per-step wall budget), not the grade. Wall time is
bounded per step, per run (``sandbox.timeout``) and per submission (``sandbox.submission_timeout``:
after it, every remaining item fails at once with "your node was too slow").

Assignments 1 and 2 are data (a YAML table, a Markdown file), read here with safe parsers.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import textwrap
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from practica.course import registry

from .guard import ERROR_NAME as OWN_WORK_ERROR
from .guard import PUBLIC_REASON as OWN_WORK_REASON
from .guard import own_work_items, prescan_all
from .rubric import DEFAULT_RUBRIC, load_rubric

ASSIGNMENTS = ("assignment1", "assignment2", "assignment3")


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


@dataclass
class GradeReport:
    source: str
    items: list[Item]
    rubric: str
    practica_version: str
    manifest: dict[str, Any] | None = None
    warnings: list[str] = field(default_factory=list)
    #: how student code was isolated: "bwrap" (bubblewrap namespaces + hard limits), "none" (hard
    #: limits only: no bwrap here), or "n/a" (no student code was run)
    isolation: str = "n/a"

    @property
    def total(self) -> float:
        return round(sum(i.points for i in self.items), 2)

    @property
    def max_total(self) -> float:
        return round(sum(i.max_points for i in self.items), 2)

    def subtotals(self) -> dict[str, dict[str, float]]:
        out: dict[str, dict[str, float]] = {}
        for i in self.items:
            s = out.setdefault(i.assignment, {"points": 0.0, "max_points": 0.0})
            s["points"] = round(s["points"] + i.points, 2)
            s["max_points"] = round(s["max_points"] + i.max_points, 2)
        return out

    def items_of(self, assignment: str) -> list[Item]:
        return [i for i in self.items if i.assignment == assignment]

    def to_json(self) -> dict[str, Any]:
        return _finite({"source": self.source, "practica_version": self.practica_version, "rubric": self.rubric,
                        "total": self.total, "max_total": self.max_total, "assignments": self.subtotals(),
                        "items": [asdict(i) for i in self.items], "manifest": self.manifest,
                        "warnings": self.warnings, "isolation": self.isolation})

    def to_table(self, width: int = 100) -> str:
        """A plain-text table: one row per item, the feedback wrapped under it."""
        lines = [f"practica grade: {self.source}", f"isolation: {self.isolation}"]
        lines += [f"warning: {w}" for w in self.warnings]
        for assignment in ASSIGNMENTS:
            items = self.items_of(assignment)
            if not items:
                continue
            sub = self.subtotals()[assignment]
            lines += ["", f"{assignment.replace('assignment', 'Assignment ')}: "
                          f"{_num(sub['points'])} / {_num(sub['max_points'])}", "-" * width]
            for i in items:
                pts = f"{_num(i.points)}/{_num(i.max_points)}" if not i.bonus_points else \
                    f"+{_num(i.points)} bonus (of {_num(i.bonus_points)})"
                head = f"  {i.status.upper():8s} {pts:>10s}  {i.title}"
                lines.append(head)
                for para in i.feedback.splitlines() or [""]:
                    lines += textwrap.wrap(para, width=width, initial_indent=" " * 22, subsequent_indent=" " * 24)
        lines = [_printable(line) for line in lines]  # student text (A2 headings, messages) holds no escapes
        lines += ["", f"TOTAL {_num(self.total)} / {_num(self.max_total)}"]
        return "\n".join(lines)


def _printable(text: str) -> str:
    from .sandbox import printable

    return printable(text)


def _num(x: float) -> str:
    return f"{x:.2f}".rstrip("0").rstrip(".")


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


# --------------------------------------------------------------------------------- inputs
def find_assignments_root(path: Path) -> Path:
    """``path`` itself when it holds ``assignment1..3``, else ``path/assignments``."""
    if (path / "assignments").is_dir():
        path = path / "assignments"
    if not any((path / a).exists() for a in ASSIGNMENTS):
        raise GradeError(f"{path} is not an assignments folder: expected assignment1/, assignment2/ or "
                         "assignment3/ in it (or a repository with assignments/, or a zip from `practica submit`)")
    return path


# --------------------------------------------------------------------------------- Assignment 1
def grade_assignment1(root: Path, rubric: dict[str, Any]) -> list[Item]:
    r = rubric["assignment1"]
    pts = float(r["points"])
    answers = root / r["answers"]
    title = f"Topics of {r['world']}: publishers, subscribers and types"
    if not answers.is_file():
        return [Item("a1.topics", "assignment1", title, 0.0, pts, "missing",
                     f"{r['answers']} not found: fill in the topic table in notebooks/01 (or the YAML file) "
                     "and save it there")]
    from .tasks import a1_check

    refused = _yaml_refusal(answers)
    if refused:
        return [Item("a1.topics", "assignment1", title, 0.0, pts, "error", f"{r['answers']} {refused}")]
    try:  # the answers are data (safe YAML), checked here against the simulator's own graph
        v = a1_check(str(answers), r["world"], list(r.get("ignore_nodes") or []))
    except Exception as exc:  # noqa: BLE001 - a file that cannot be read or parsed
        return [Item("a1.topics", "assignment1", title, 0.0, pts, "error",
                     f"could not check {r['answers']}: {type(exc).__name__}: {exc}")]
    extra = sum(1 for p in v["problems"] if p["kind"] == "extra_topic")
    earned = max(0.0, pts * float(v["score"]) - float(r["extra_topic_penalty"]) * extra)
    earned = round(earned, 2)
    n = int(r["max_feedback_lines"])
    missing = [p["topic"] for p in v["problems"] if p["kind"] == "missing_topic"]
    msgs = [p["message"] for p in v["problems"] if p["kind"] != "missing_topic"]
    if missing:  # one line for all the missing topics, after the rows that are wrong
        msgs.append(f"{len(missing)} topic(s) of the running system are missing from your table: "
                    + ", ".join(missing))
    head = f"{len(v['correct'])}/{len(v['checked'])} topics entirely right"
    if not msgs:
        feedback = f"all good: {head}"
    else:
        feedback = "\n".join([f"{head}; to fix:", *[f"- {m}" for m in msgs[:n]],
                              *([f"- ... and {len(msgs) - n} more"] if len(msgs) > n else [])])
    status = "pass" if earned >= pts else ("fail" if earned == 0 else "partial")
    return [Item("a1.topics", "assignment1", title, earned, pts, status, feedback,
                 details={"score": v["score"], "problems": v["problems"]})]


#: the largest answers.yaml the grader parses (the table of demo_1robot is a few kB)
MAX_ANSWERS_BYTES = 1_000_000


def _yaml_refusal(path: Path) -> str | None:
    """Why a YAML file is not parsed here, or None. It is parsed in the grader's own process, so
    aliases are refused: nine nested ``*refs`` expand to 9**9 strings (a billion-laughs bomb that
    hangs the grader while safe_load itself stays small)."""
    import yaml

    if path.stat().st_size > MAX_ANSWERS_BYTES:
        return f"is larger than {MAX_ANSWERS_BYTES // 1000} kB: the topic table is a few kB, write only the table"
    try:
        for token in yaml.scan(path.read_text(encoding="utf-8", errors="replace"), Loader=yaml.SafeLoader):
            if isinstance(token, (yaml.AliasToken, yaml.AnchorToken)):
                return "uses YAML anchors or aliases (&name / *name): write each row out in full"
    except yaml.YAMLError:
        return None  # the check itself reports the syntax error, with its line
    return None


# --------------------------------------------------------------------------------- Assignment 2
def grade_assignment2(root: Path, rubric: dict[str, Any]) -> list[Item]:
    from .assignment2 import DEFAULT_TEMPLATE, image_exists, parse_answers

    r = rubric["assignment2"]
    per, shot_pts, min_words = float(r["points_per_answer"]), float(r["screenshot_points"]), int(r["min_words"])
    answers = root / r["answers"]
    if not answers.is_file():
        return [Item("a2.answers", "assignment2", "Answers", 0.0, per, "missing",
                     f"{r['answers']} not found: write your answers (and link your screenshots) there")]
    template_path = Path(r["template"]) if r.get("template") else DEFAULT_TEMPLATE
    if not template_path.is_absolute() and r.get("template"):
        template_path = root / template_path
    template = template_path.read_text(encoding="utf-8") if template_path.is_file() else None
    questions = parse_answers(answers.read_text(encoding="utf-8", errors="replace"), template)
    if not questions:
        return [Item("a2.answers", "assignment2", "Answers", 0.0, per, "fail",
                     f"{r['answers']} has no '## ...' question headings: keep the template's headings and "
                     "write each answer under its question")]
    items = []
    exts = tuple(e.lower() for e in r["image_extensions"])
    for n, q in enumerate(questions, start=1):
        words = q.words
        ok = words >= min_words
        items.append(Item(
            f"a2.q{n}", "assignment2", f"Q{n} {q.heading}"[:70], per if ok else 0.0, per,
            "pass" if ok else ("todo" if words == 0 else "fail"),
            f"answered ({words} words)" if ok else
            (f"not answered yet (line {q.line} of {r['answers']}): write your answer under the heading"
             if words == 0 else
             f"only {words} words: explain what you did and what you saw in at least {min_words} words")))
        if q.asks_image and shot_pts > 0:
            local = [i for i in q.images if image_exists(i, answers.parent)]
            bad_ext = [i for i in local if not i.lower().endswith(exts)]
            missing = [i for i in q.images if i not in local]
            good = [i for i in local if i not in bad_ext]
            if good:
                fb, st = f"{len(good)} image(s) attached: {', '.join(good)}", "pass"
            elif missing:
                fb, st = (f"image link(s) {', '.join(missing)} point to no file next to {r['answers']}: "
                          "put the files in assignments/assignment2/ and link them with a relative path"), "fail"
            elif bad_ext:
                fb, st = f"{', '.join(bad_ext)}: not an image ({', '.join(exts)})", "fail"
            else:
                fb, st = ("this question asks for screenshots: link them under your answer, e.g. "
                          "![the crash](../../outputs/02_crash.png), or copy them next to answers.md"), "todo"
            items.append(Item(f"a2.q{n}.screenshot", "assignment2", f"Q{n} screenshot(s)", shot_pts if good else 0.0,
                              shot_pts, st, fb))
    return items


# --------------------------------------------------------------------------------- Assignment 3
def _check_keys() -> list[str]:
    from practica.checks import assignment3 as a3

    return [fn.__name__.removeprefix("check_") for fn in (*a3.BUG_CHECKS.values(), *a3.DRIVE_CHECKS)]


def _check_fns() -> dict[str, Callable[[Any], Any]]:
    from practica.checks import assignment3 as a3

    return {fn.__name__.removeprefix("check_"): fn for fn in (*a3.BUG_CHECKS.values(), *a3.DRIVE_CHECKS)}


def _check_points(rubric: dict[str, Any]) -> dict[str, float]:
    r = rubric["assignment3"]["checks"]
    return {k: float((r.get("points") or {}).get(k, r["points_each"])) for k in _check_keys()}


def _check_item(c: Any, pts: float) -> Item:
    status = {"pass": "pass", "fail": "fail", "todo": "todo", "error": "error"}.get(c.status, "error")
    bug = f" (bug {c.bug})" if c.bug else ""
    return Item(f"a3.check.{c.key}", "assignment3", f"{c.title}{bug}", pts if status == "pass" else 0.0, pts,
                status, c.message, details=_finite(_plain(c.details or {})))


def _plain(value: Any) -> Any:
    """JSON-safe copy of check details (numpy scalars and arrays to numbers and lists)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return _plain(value.tolist())
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return repr(value)


def grade_checks(module: Any, rubric: dict[str, Any], progress: Callable[[str], None]) -> list[Item]:
    """Every behavioural check, run here on the proxy of the student's module."""
    import secrets

    from practica.checks import assignment3 as a3

    pts = _check_points(rubric)
    fns = _check_fns()
    items = []
    with a3.varied_inputs(secrets.randbits(63)):  # inputs the submission cannot have looked up
        for k in _check_keys():
            progress(f"assignment 3: check {k}")
            items.append(_check_item(fns[k](module), pts[k]))
    return items


def _check_titles() -> dict[str, str]:
    """Titles for checks that never ran (their own titles come with their results)."""
    from practica.checks import assignment3 as a3

    out = {fn.__name__.removeprefix("check_"): f"Check {fn.__name__.removeprefix('check_')} (bug {bug})"
           for bug, fn in a3.BUG_CHECKS.items()}
    for fn in a3.DRIVE_CHECKS:
        key = fn.__name__.removeprefix("check_")
        out[key] = f"Check {key}"
    return out


def run_scenario_remote(module: Any, path: Path) -> dict[str, Any]:
    """One scenario on the one run loop (:func:`practica.nav.runner.run_scenario_with`): simulator,
    clock and metrics here; the student's node in its sandboxed child, bridged in lockstep (or an
    in-process module, for tests). A node that raises, hangs or exits ends the run as an error."""
    from practica.checks import assignment3 as a3
    from practica.nav.runner import controller_topics, run_scenario_with
    from practica.nav.scenario import load_scenario

    scenario = load_scenario(path)
    held: dict[str, Any] = {}

    def wire(ctx: Any) -> Any:
        held["ctrl"] = a3._start_node(module, ctx.create_node("potential_fields_nav"), **controller_topics(ctx))
        return held["ctrl"]

    def on_step(_ctx: Any, _controller: Any, _t: float) -> None:
        a3._raise_if_failed(held.get("ctrl"))

    try:
        with a3._quiet_nodes():  # the node's log lines are not the grader's output
            r = run_scenario_with(scenario, wire, on_step=on_step)
    finally:
        a3._close_node(held.get("ctrl"))
    out = r.to_json(trajectory=False)
    root = getattr(r, "error", None)
    root = a3._root_cause(root) if root is not None else None
    if r.outcome == "error" and root is not None and hasattr(root, "student_type"):
        out["message"] = str(root)
    if r.outcome == "error":  # what failed, by kind only (a hidden scenario's feedback quotes no student text)
        out["error_type"] = getattr(root, "student_type", None) or (type(root).__name__ if root is not None else None)
    if r.outcome == "timeout":
        out["why"] = a3.why_not_there(r, tolerance=scenario.tolerance)
    out["description"] = scenario.description
    return _finite(out)


def _scenario_feedback(v: dict[str, Any], points: float, r: dict[str, Any],
                       hidden: bool = False) -> tuple[float, str, str]:
    """(points earned, status, feedback) for one run's metrics.

    ``hidden``: the scenario is one of ``--scenarios DIR``. Its feedback then quotes nothing the
    student's code wrote (an exception's message, file, line or class name): a node observes the
    hidden scenario (its goal, its laser returns) and could raise them as text to read them in its
    own report. What the grader measured (outcome, time, distances, what was hit) is still said.
    """
    outcome = v["outcome"]
    t = v.get("time") or 0.0
    osc = int(v.get("omega_sign_changes") or 0)
    limit = int(r["oscillation_limit"])
    clear = v.get("min_clearance")
    clear_txt = "n/a (nothing in range)" if clear is None else f"{clear:.2f} m"
    if outcome == "success":
        ratio = v.get("path_ratio")
        summary = (f"path {ratio:.2f}x the straight line, " if ratio else "") + f"min clearance {clear_txt}"
        if osc > limit:
            earned = points * (1.0 - float(r["oscillation_penalty"]))
            return earned, "partial", (
                f"reached the goal in {t:.1f} s but oscillated: {osc} omega sign changes (more than {limit}); "
                f"damp the heading (lower k_w, a dead-band on omega, or smooth the repulsion); {summary}")
        return points, "pass", f"reached the goal in {t:.1f} s; {osc} omega sign changes; {summary}"
    if outcome == "collision":
        hit = v.get("hit") or {}
        what = hit.get("label", "an obstacle")
        where = f" at ({hit['point'][0]:.1f}, {hit['point'][1]:.1f})" if hit.get("point") else ""
        return 0.0, "fail", (
            f"collided with {what}{where} at t={t:.1f} s: raise k_rep or the influence distance, check "
            "robot_radius, and slow down when an obstacle is ahead")
    if outcome == "timeout":
        straight = v.get("straight_line") or 0.0
        final = v.get("final_distance") or 0.0
        progress = max(0.0, 1.0 - final / straight) if straight > 0 else 0.0
        earned = points * float(r["timeout_progress_credit"]) * progress
        why = v.get("why") or "it did not get there"
        return earned, "fail", (
            f"did not reach the goal within {t:.0f} s: ended {final:.1f} m short, after covering "
            f"{100 * progress:.0f}% of the distance; {why}")
    if hidden:
        kind = v.get("error_type")
        what = "a piece is not implemented yet" if kind == "NotImplementedError" else _public_failure(kind)
        return 0.0, "error", (f"your node failed in this hidden scenario: {what}. Its message, file and line are not "
                              "shown for hidden scenarios (they could carry the scenario's data): run your node on "
                              "the bundled scenarios, and by hand, to see where")
    return 0.0, "error", f"your node failed: {v.get('message') or 'an error (no message)'}"


def grade_scenarios(module: Any, rubric: dict[str, Any], hidden_dir: Path | None,
                    progress: Callable[[str], None], warnings: list[str], skip: bool = False) -> list[Item]:
    """One item per scenario; ``skip`` (nothing implemented yet) scores them without running."""
    from practica.nav.scenario import ScenarioError, bundled_scenarios, load_scenario

    r = rubric["assignment3"]["scenarios"]
    pts, bonus_pts = float(r["points"]), float(r["bonus_points"])
    graded, bonus = list(r.get("graded") or []), list(r.get("bonus") or [])
    suite = {p.stem: p for p in bundled_scenarios()}
    for name in graded + bonus:
        if name not in suite:
            warnings.append(f"rubric names scenario {name!r}, which is not in the bundled suite ({', '.join(suite)})")
    runs: list[tuple[str, Path, bool, str]] = []  # id, path, is_bonus, label
    for name, path in suite.items():
        runs.append((f"a3.scenario.{name}", path, name not in graded, name))
    if hidden_dir is not None:
        files = sorted(hidden_dir.glob("*.yaml")) + sorted(hidden_dir.glob("*.yml"))
        if not files:
            raise GradeError(f"--scenarios {hidden_dir}: no *.yaml scenario files there")
        for path in files:
            try:
                sc = load_scenario(path)
            except ScenarioError as exc:
                raise GradeError(f"hidden scenario: {exc}") from None
            runs.append((f"a3.hidden.{sc.name}", path, False, f"hidden: {sc.name}"))
    items = []
    no_steering = None if skip else _steering_gate(module, progress)
    for item_id, path, is_bonus, label in runs:
        full = bonus_pts if is_bonus else pts
        title = f"Scenario {label}" + (" (bonus)" if is_bonus else "")
        if skip:
            items.append(Item(item_id, "assignment3", title, 0.0, 0.0 if is_bonus else full, "todo",
                              "not run: nothing is implemented yet (fill in the TODOs; the checks above say which)",
                              bonus_points=full if is_bonus else 0.0))
            continue
        if no_steering is not None:
            items.append(Item(item_id, "assignment3", title, 0.0, 0.0 if is_bonus else full, "fail",
                              f"not run: scenario points go to a node that steers toward its goal, and {no_steering}."
                              " Fix that first (the heading check and the pieces' checks say where)",
                              bonus_points=full if is_bonus else 0.0, details={"steering": False}))
            continue
        progress(f"assignment 3: scenario {label}")
        try:
            value = run_scenario_remote(module, path)
        except Exception as exc:  # noqa: BLE001 - the grader's own side failed on this scenario
            earned, status = 0.0, "error"
            fb = f"the grader could not run this scenario ({type(exc).__name__}: {exc}); tell your instructor"
            details: dict[str, Any] = {"grader_error": True}
        else:
            earned, status, fb = _scenario_feedback(value, full, r, hidden=item_id.startswith("a3.hidden."))
            details = {k: value.get(k) for k in ("outcome", "time", "path_length", "path_ratio", "min_clearance",
                                                 "final_distance", "omega_sign_changes", "hit")}
        earned = round(earned, 2)
        items.append(Item(item_id, "assignment3", title, earned, 0.0 if is_bonus else full, status, fb,
                          bonus_points=full if is_bonus else 0.0, details=details))
    return items


def _steering_gate(module: Any, progress: Callable[[str], None]) -> str | None:
    """Why the node earns no scenario points (it does not steer toward a goal beside it), or None.

    See :func:`practica.checks.assignment3.steering_failure`: scenarios whose goal lies straight
    ahead of the start are solved by a robot that drives blind, so scenario points require the
    node to turn toward free goals on either side first (poses and bearings from a secret seed).
    The node's own failure there (an exception, a hang) is said without its text.
    """
    import secrets

    from practica.checks import assignment3 as a3

    progress("assignment 3: does the node steer toward its goal?")
    try:
        with a3.varied_inputs(secrets.randbits(63)), a3._quiet_nodes():
            return a3.steering_failure(module)
    except NotImplementedError:
        return "your node still has a piece that is not implemented"
    except Exception as exc:  # noqa: BLE001 - the student's node failed on a goal beside it
        kind = getattr(a3._root_cause(exc), "student_type", None)
        if kind is None:  # the grader's own side: no points either way, and the instructor is told
            return (f"the grader could not send your node a goal beside the robot ({type(exc).__name__}); this is "
                    "not your code's fault: tell your instructor")
        return f"your node failed when sent a goal beside the robot ({_public_failure(kind)})"


def _public_failure(kind: str | None) -> str:
    """A failure described without anything the student's code chose (message, file, line, class)."""
    import builtins

    if kind == OWN_WORK_ERROR:
        return OWN_WORK_REASON
    if kind == "Timeout":
        return "it was too slow: a callback did not return within the step budget, or the run used its wall time"
    if kind in ("Exit", "Ended"):
        return "its process exited or its node stopped before the run was over"
    if kind in ("ProtocolError", "BadResult"):
        return "its process sent something that is not a valid answer"
    builtin = getattr(builtins, kind or "", None)
    if isinstance(builtin, type) and issubclass(builtin, BaseException):
        return f"it raised {kind}"
    return "it raised an exception"


def _stage(folder: Path, dest: Path, max_bytes: int = 50 * 1024 * 1024) -> Path:
    """A copy of the student's assignment folder that the sandbox may read (and nothing else)."""
    import os
    import stat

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
            if total > max_bytes:
                break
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


def grade_assignment3(root: Path, rubric: dict[str, Any], hidden_dir: Path | None,
                      progress: Callable[[str], None], warnings: list[str], *, isolation: str = "auto",
                      limits: Any = None, timeouts: dict[str, float] | None = None,
                      used: list[str] | None = None) -> list[Item]:
    from .remote import RemoteModule

    rel = Path(rubric["assignment3"]["module"])
    module_path = root / rel
    if not module_path.is_file():
        return [Item("a3.module", "assignment3", "Potential fields node", 0.0, _a3_max(rubric, hidden_dir), "missing",
                     f"{rubric['assignment3']['module']} not found: keep your node at that path")]
    progress("assignment 3: importing your module (in the sandbox)")
    t = timeouts or {}
    with tempfile.TemporaryDirectory(prefix="practica-stage-") as tmp:
        stage = _stage(module_path.parent, Path(tmp) / "files")
        try:
            module = RemoteModule(stage / rel.name, files=stage, limits=limits, isolation=isolation,
                                  call_timeout=t.get("call", 10.0), step_timeout=t.get("step", 2.0),
                                  run_timeout=t.get("run", 60.0), total_timeout=t.get("total", 240.0))
        except ImportError as exc:
            if used is not None:
                used.append(getattr(exc, "isolation", "none"))
            return _all_failed(rubric, hidden_dir, f"your module could not be imported: {exc}")
        if used is not None:
            used.append(module.isolation)
        try:
            checks = grade_checks(module, rubric, progress)
            scenarios = grade_scenarios(module, rubric, hidden_dir, progress, warnings,
                                        skip=all(c.status == "todo" for c in checks))
        finally:
            module.close()
    return checks + scenarios


def _all_failed(rubric: dict[str, Any], hidden_dir: Path | None, feedback: str) -> list[Item]:
    """Every A3 item at 0 points with the same feedback (the module cannot even be imported)."""
    from practica.nav.scenario import bundled_scenarios

    c, s = rubric["assignment3"]["checks"], rubric["assignment3"]["scenarios"]
    titles = _check_titles()
    items = [Item(f"a3.check.{k}", "assignment3", titles.get(k, k), 0.0,
                  float((c.get("points") or {}).get(k, c["points_each"])), "error", feedback)
             for k in _check_keys()]
    graded = set(s.get("graded") or [])
    for p in bundled_scenarios():
        bonus = p.stem not in graded
        full = float(s["bonus_points"] if bonus else s["points"])
        items.append(Item(f"a3.scenario.{p.stem}", "assignment3", f"Scenario {p.stem}" + (" (bonus)" if bonus else ""),
                          0.0, 0.0 if bonus else full, "error", feedback, bonus_points=full if bonus else 0.0))
    for p in sorted(hidden_dir.glob("*.y*ml")) if hidden_dir else []:
        items.append(Item(f"a3.hidden.{p.stem}", "assignment3", f"Scenario hidden: {p.stem}", 0.0,
                          float(s["points"]), "error", feedback))
    return items


def _a3_max(rubric: dict[str, Any], hidden_dir: Path | None) -> float:
    from practica.nav.scenario import bundled_scenarios

    s = rubric["assignment3"]["scenarios"]
    checks = sum(_check_points(rubric).values())
    suite = {p.stem for p in bundled_scenarios()}
    graded = len([n for n in s.get("graded") or [] if n in suite])
    hidden = len(list(hidden_dir.glob("*.y*ml"))) if hidden_dir else 0
    return checks + float(s["points"]) * (graded + hidden)


# --------------------------------------------------------------------------------- entry point
def grade(path: str | Path, *, rubric: str | Path | None = None, scenarios: str | Path | None = None,
          timeout: float | None = None, progress: Callable[[str], None] | None = None,
          verify: bool = True, require_isolation: bool = False) -> GradeReport:
    """Grade an ``assignments/`` folder (or a repository containing one, or a submission zip).

    ``require_isolation``: refuse (:class:`GradeError`) unless student code can run under
    bubblewrap; otherwise a machine without it grades with hard limits only and the report says
    ``isolation: none``.
    """
    import practica

    from .sandbox import Limits, isolation_available
    from .submission import SubmissionError, extract_submission

    path = Path(path)
    progress = progress or (lambda _msg: None)
    rub = load_rubric(rubric)
    sb = rub["sandbox"]
    if require_isolation and not isolation_available():
        raise GradeError("--require-isolation: bubblewrap (bwrap) is not installed or cannot create namespaces "
                         "here, so student code cannot be isolated. Install it (sudo apt-get install bubblewrap) "
                         "or grade without --require-isolation")
    hidden_dir = Path(scenarios) if scenarios else None
    if hidden_dir is not None and not hidden_dir.is_dir():
        raise GradeError(f"--scenarios {hidden_dir}: not a folder")
    tmp: Path | None = None
    manifest = None
    warnings: list[str] = []
    try:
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
        run_s = float(timeout or sb["timeout"])
        limits = Limits(memory_mb=sb.get("memory_mb"), cpu_s=int(sb.get("cpu_seconds", 300)),
                        nproc=int(sb.get("processes", 64)), fsize_mb=int(sb.get("file_size_mb", 64)))
        timeouts = {"run": run_s, "step": float(sb.get("step_timeout", 2.0)),
                    "call": float(sb.get("call_timeout", 10.0)),
                    "total": float(sb.get("submission_timeout", 240.0))}
        items: list[Item] = []
        progress("assignment 1")
        items += grade_assignment1(root, rub)
        progress("assignment 2")
        items += grade_assignment2(root, rub)
        used: list[str] = []
        items += own_work_items(grade_assignment3(root, rub, hidden_dir, progress, warnings,
                                                  isolation="bwrap" if require_isolation else "auto", limits=limits,
                                                  timeouts=timeouts, used=used))
        warnings += prescan_all(root, (f for a in registry.assignments() for f in a.code_files))
        isolation = used[0] if used else "n/a"
        if isolation == "none":
            warnings.append("isolation: none (bubblewrap is not available here): student code ran with hard "
                            "resource limits but could read and write what this user can")
        return GradeReport(source=str(path), items=items, rubric=str(rubric or DEFAULT_RUBRIC),
                           practica_version=practica.__version__, manifest=manifest, warnings=warnings,
                           isolation=isolation)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


__all__ = ["GradeError", "GradeReport", "Item", "find_assignments_root", "grade", "run_scenario_remote"]
