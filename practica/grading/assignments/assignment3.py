"""Assignment 3 (potential fields): the behavioural checks, then the node on the scenario suite.

Every check of :mod:`practica.checks.assignment3` (the ten classic bugs and three drives) runs in
the grader's process on the proxy of the student's module (:class:`~.remote.RemoteModule`), its
crafted inputs varied by a seed derived from the course key and the submission (each check its
own: :meth:`~.items.GradeContext.seed`). Then the student's node drives the bundled scenario suite
and any hidden scenarios of ``--scenarios DIR`` (:mod:`.scenarios`). Scenarios the textbook method
cannot solve (U-trap, narrow passages) are bonus points beyond the maximum.

Scenario points go only to a node that steers toward free goals beside the robot
(:func:`steering_gate`): several scenarios put the goal straight ahead of the start, where a robot
driving blind arrives by geometry. A hidden scenario's feedback never quotes the student's own
text (:func:`scenario_feedback`).
"""

from __future__ import annotations

import builtins
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from practica.checks import assignment3 as a3
from practica.checks.framework import (
    CheckResult,
    check_session,
    quiet_nodes,
    root_cause,
    varied_inputs,
)
from practica.course import registry
from practica.course.registry import ItemSpec
from practica.nav.scenario import load_scenario

from ..items import (
    GradeContext,
    Item,
    ScenarioRef,
    finite,
    is_grader_error,
    item_of,
    scenario_items,
)
from ..runs import Pool, run_side_by_side
from ..sandbox.guard import ERROR_NAME as OWN_WORK_ERROR
from ..sandbox.guard import PUBLIC_REASON as OWN_WORK_REASON
from ..scenarios import run_scenario_remote

#: how :func:`steering_gate` marks a reason that is the grader's own failure, not the node's
GRADER_SIDE = "grader: "
#: every check, in the order they run (and their columns appear): bugs 1-10, then the drives
CHECKS = (*a3.BUG_CHECKS.values(), *a3.DRIVE_CHECKS)


def items(section: dict[str, Any], scenarios: list[ScenarioRef]) -> list[ItemSpec]:
    """One item per check (``checks.points_each``, or its ``checks.points`` override), then one
    per scenario."""
    c = section["checks"]
    out = []
    for fn in CHECKS:
        pts = float((c.get("points") or {}).get(fn.key, c["points_each"]))
        bug = f" (bug {fn.bug})" if fn.bug else ""
        out.append(ItemSpec(registry.item_id("assignment3", "check", fn.key), f"{fn.title}{bug}", pts, check=fn))
    return out + scenario_items(scenarios, section)


def grade(ctx: GradeContext) -> list[Item]:
    """The checks, then the scenarios (not run while nothing is implemented), in one check
    session: a drive or scenario that fails names the bug check that failed before it (the
    workers that run drives are forked inside it, once the bug checks are done).

    Node runs go side by side where cores are free (:class:`.runs.Pool`): the checks that only
    drive the node (:data:`practica.checks.assignment3.DRIVE_CHECKS`) with the graded scenarios,
    then the bonus ones, longest first. Everything else (the other checks, the gates) runs here
    first, in the order a serial grade runs it: what the student's code leaves in its sandbox's
    scratch on the way is met in the same order. One at a time (one job, a batch's worker), every
    run goes in a serial grade's order: the checks, the drives, the gate, the scenarios in the
    items' order. The items are the same however many runs go at once."""
    with check_session():
        specs = [s for s in ctx.items if not isinstance(s.check, ScenarioRef) and callable(s.check)]
        drives = [s.id for s in specs if s.check in a3.DRIVE_CHECKS]
        r = ctx.section["scenarios"]
        runs = {s.id: check_run(ctx, s) for s in specs if s.id in drives}
        runs.update({s.id: scenario_run(ctx, s, r) for s in ctx.items if isinstance(s.check, ScenarioRef)})
        with Pool(ctx.module, {k: v.task for k, v in runs.items()}, jobs=getattr(ctx.module, "jobs", None),
                  started=lambda k: ctx.progress(runs[k].label)) as pool:
            done = {s.id: run_check(ctx, s) for s in specs if s.id not in drives}

            def take(ids: list[str]) -> None:
                done.update({k: runs[k].item(v) for k, v in pool.take(ids).items()})

            # the drives run next when they decide whether the scenarios run (everything else is
            # todo), or when the runs go one at a time: a serial grade's order (the wall budget
            # of a submission slow on purpose runs out on the same items as before)
            if pool.serial or all(i.status == "todo" for i in done.values()):
                pool.submit(drives)
                take(drives)
            skip = all(d in done for d in drives) and all(i.status == "todo" for i in done.values())
            _grade_scenarios(ctx, skip, pool, take, done, first=[d for d in drives if d not in done])
        return [done[s.id] for s in specs] + [done[s.id] for s in ctx.items if isinstance(s.check, ScenarioRef)]


# --------------------------------------------------------------------------------- runs
@dataclass
class Run:
    """One node run of the grade that may go side by side with others (:class:`.runs.Pool`)."""

    spec: ItemSpec
    #: the progress line when it starts
    label: str
    #: the run, here or in a worker: JSON data
    task: Callable[[], Any]
    #: its item, here, from what ``task`` returned
    item: Callable[[Any], Item]


# --------------------------------------------------------------------------------- the checks
def _check_item(ctx: GradeContext, spec: ItemSpec, c: CheckResult) -> Item:
    status = {"pass": "pass", "fail": "fail", "todo": "todo", "error": "error"}.get(c.status, "error")
    return item_of(spec, ctx.assignment.key, spec.points if status == "pass" else 0.0, status, c.message,
                   details=finite(c.details or {}))


def run_check(ctx: GradeContext, spec: ItemSpec) -> Item:
    """One behavioural check, run here on the proxy of the student's module, on inputs varied by
    its own seed (the same submission meets the same inputs at every grading)."""
    ctx.progress(f"assignment 3: check {spec.check.key}")
    with varied_inputs(ctx.seed(spec.id)):  # inputs the submission cannot have looked up
        return _check_item(ctx, spec, spec.check(ctx.module))


def check_run(ctx: GradeContext, spec: ItemSpec) -> Run:
    """:func:`run_check` as a :class:`Run` (for a check that only drives the node)."""
    def task() -> dict[str, Any]:
        with varied_inputs(ctx.seed(spec.id)):
            c = spec.check(ctx.module)
        return {"status": c.status, "message": c.message, "details": finite(c.details or {})}

    def item(out: dict[str, Any]) -> Item:
        return _check_item(ctx, spec, CheckResult(spec.check.key, spec.check.title, spec.check.bug, out["status"],
                                                  out["message"], out["details"]))

    return Run(spec, f"assignment 3: check {spec.check.key}", task, item)


def grade_checks(ctx: GradeContext) -> list[Item]:
    """Every behavioural check (:func:`run_check`), in order."""
    return [run_check(ctx, spec) for spec in ctx.items
            if not isinstance(spec.check, ScenarioRef) and callable(spec.check)]


# --------------------------------------------------------------------------------- the scenarios
def grade_scenarios(ctx: GradeContext, skip: bool = False) -> list[Item]:
    """One item per scenario; ``skip`` (nothing implemented yet) scores them without running.

    Two gates, so that points pay for navigation and not for geometry: every scenario needs a node
    that steers toward goals beside it (:func:`steering_gate`), and a bonus scenario (with
    ``scenarios.bonus_requires_graded``) one that also reached the goal in every graded scenario
    (:func:`bonus_gate`): a node that does not keep its distance from obstacles reaches the goals
    set next to a pillar or a wall, which the textbook field cannot, by ignoring them."""
    r = ctx.section["scenarios"]
    specs = [s for s in ctx.items if isinstance(s.check, ScenarioRef)]
    runs = {s.id: scenario_run(ctx, s, r) for s in specs}
    done: dict[str, Item] = {}
    with Pool(ctx.module, {k: v.task for k, v in runs.items()}, jobs=getattr(ctx.module, "jobs", None),
              started=lambda k: ctx.progress(runs[k].label)) as pool:
        def take(ids: list[str]) -> None:
            done.update({k: runs[k].item(v) for k, v in pool.take(ids).items()})

        _grade_scenarios(ctx, skip, pool, take, done)
    return [done[s.id] for s in specs]


def _grade_scenarios(ctx: GradeContext, skip: bool, pool: Pool, take: Callable[[list[str]], None],
                     done: dict[str, Item], first: list[str] | None = None) -> None:
    """:func:`grade_scenarios` on ``pool`` (its tasks: one per scenario, keyed by item id), the
    items put in ``done`` (``take(ids)`` waits for runs and puts their items there). ``first``:
    more runs of ``pool`` (the drive checks), started after the steering gate, with the graded
    scenarios."""
    r = ctx.section["scenarios"]
    key = ctx.assignment.key
    specs = [s for s in ctx.items if isinstance(s.check, ScenarioRef)]
    first = list(first or [])
    no_steering = None if skip or not specs else steering_gate(ctx)
    if skip or no_steering is not None:
        for spec in specs:
            if skip:
                done[spec.id] = item_of(spec, key, 0.0, "todo", "not run: nothing is implemented yet (fill in the "
                                                                  "TODOs; the checks above say which)")
            elif no_steering.startswith(GRADER_SIDE):  # not the node's doing: costs nothing
                done[spec.id] = item_of(spec, key, 0.0, "error", f"not run: {no_steering[len(GRADER_SIDE):]}",
                                        details={"grader_error": True})
            else:
                done[spec.id] = item_of(spec, key, 0.0, "fail",
                                        f"not run: scenario points go to a node that steers toward its goal, and "
                                        f"{no_steering}. Fix that first (the heading check and the pieces' checks "
                                        "say where)", details={"steering": False})
        pool.submit(first)
        take(first)
        return
    # graded (and hidden) scenarios first: the bonus gate reads their outcomes
    graded = [s.id for s in specs if not s.check.bonus]
    bonus = [s.id for s in specs if s.check.bonus]
    gated = bool(bonus) and bool(graded) and r.get("bonus_requires_graded", True)

    def order(ids: list[str]) -> list[str]:  # one at a time: in the items' order, as a serial grade
        return ids if pool.serial else longest_first(ctx, ids)

    pool.submit(order(first + graded))
    if gated:  # a worker the graded runs leave idle starts the bonus runs, in case the gate lets them through
        pool.submit(order(bonus), speculative=True)
        take(graded)
        graded = []
        unsolved = bonus_gate(specs, done)
        if unsolved:
            pool.cancel(bonus)
            for spec in specs:
                if spec.id in bonus:
                    done[spec.id] = item_of(spec, key, 0.0, "fail",
                                            f"not run: bonus points go to a node that reaches the goal in every "
                                            f"graded scenario first, and yours did not in {unsolved}",
                                            details={"bonus_gate": False})
            bonus = []
    pool.submit(order(bonus))
    take(first + graded + bonus)


def longest_first(ctx: GradeContext, ids: list[str]) -> list[str]:
    """``ids`` (drive checks and scenarios) in the order that finishes side-by-side runs soonest:
    the longest a run can last first (its time limit; a scenario's, a drive's), which keeps a long
    run from starting last on a worker while the others idle. Results do not depend on it."""
    specs = {s.id: s for s in ctx.items}

    def limit(i: str) -> float:
        check = specs[i].check
        if isinstance(check, ScenarioRef):
            try:
                return float(load_scenario(check.path).timeout)
            except Exception:  # noqa: BLE001 - a scenario that does not load fails in its own run
                return 0.0
        drive = a3.DRIVES.get(str(getattr(check, "key", "")).removeprefix("drive_"))
        return float(drive[2]) if drive else 0.0

    return sorted(ids, key=limit, reverse=True)


def scenario_run(ctx: GradeContext, spec: ItemSpec, r: dict[str, Any]) -> Run:
    """The node on one scenario, as a :class:`Run` (its item: :func:`scenario_item`)."""
    ref: ScenarioRef = spec.check

    def task() -> dict[str, Any]:
        try:
            return {"value": run_scenario_remote(ctx.module, ref.path, ctx.assignment.node)}
        except Exception as exc:  # noqa: BLE001 - the grader's own side failed on this scenario
            return {"failed": [type(exc).__name__, str(exc)]}

    return Run(spec, f"assignment 3: scenario {ref.label}", task, lambda out: scenario_item(ctx, spec, out, r))


def run_scenarios(ctx: GradeContext, specs: list[ItemSpec], r: dict[str, Any]) -> list[Item]:
    """The node on each of ``specs``' scenarios: their items, in order, the runs side by side
    where cores are free (the items are the ones of :func:`run_one_scenario`)."""
    runs = [scenario_run(ctx, s, r) for s in specs]
    outs = run_side_by_side(ctx.module, [x.task for x in runs], jobs=getattr(ctx.module, "jobs", None),
                            started=lambda i: ctx.progress(runs[i].label))
    return [x.item(out) for x, out in zip(runs, outs, strict=True)]


def run_one_scenario(ctx: GradeContext, spec: ItemSpec, full: float, r: dict[str, Any]) -> Item:
    """The node on one scenario: its item, with the run's figures as the measure (rescoring
    applies a new rubric's points and penalties to them: :func:`points_of`)."""
    ref: ScenarioRef = spec.check
    ctx.progress(f"assignment 3: scenario {ref.label}")
    try:
        out = {"value": run_scenario_remote(ctx.module, ref.path, ctx.assignment.node)}
    except Exception as exc:  # noqa: BLE001 - the grader's own side failed on this scenario
        out = {"failed": [type(exc).__name__, str(exc)]}
    return scenario_item(ctx, spec, out, r, full)


def scenario_item(ctx: GradeContext, spec: ItemSpec, out: dict[str, Any], r: dict[str, Any],
                  full: float | None = None) -> Item:
    """The item of one scenario run: ``out`` is ``{"value": metrics}`` (:func:`.scenarios.run_scenario_remote`)
    or ``{"failed": [type, message]}`` when the grader's side could not run it."""
    ref: ScenarioRef = spec.check
    full = spec.bonus or spec.points if full is None else full
    if "failed" in out:
        kind, text = out["failed"]
        return item_of(spec, ctx.assignment.key, 0.0, "error",
                       f"the grader could not run this scenario ({kind}: {text}); tell your instructor",
                       details={"grader_error": True})
    value = out["value"]
    earned, status, fb = scenario_feedback(value, full, r, hidden=ref.hidden)
    details = {k: value.get(k) for k in ("outcome", "time", "path_length", "path_ratio", "min_clearance",
                                         "final_distance", "omega_sign_changes", "hit")}
    return item_of(spec, ctx.assignment.key, earned, status, fb, details=details, measure=scenario_measure(value))


def bonus_gate(specs: list[ItemSpec], done: dict[str, Item]) -> str | None:
    """The graded scenarios (bundled ones by name, hidden ones as "a hidden scenario") whose goal
    the node did not reach, as a phrase; None when it reached every one."""
    missed = [s.check for s in specs if not (s.bonus and not s.points) and s.id in done
              and not is_grader_error(done[s.id])  # the grader's failure gates no one
              and (done[s.id].details or {}).get("outcome") != "success"]
    if not missed:
        return None
    names = [ref.name for ref in missed if not ref.hidden]
    hidden = sum(1 for ref in missed if ref.hidden)
    if hidden:
        names.append(f"{hidden} hidden scenario(s)")
    return ", ".join(names)


def scenario_measure(v: dict[str, Any]) -> dict[str, Any]:
    """What a run's points are computed from (:func:`scenario_points`), kept in the report."""
    straight = v.get("straight_line") or 0.0
    final = v.get("final_distance") or 0.0
    return {"outcome": v.get("outcome"), "omega_sign_changes": int(v.get("omega_sign_changes") or 0),
            "progress": max(0.0, 1.0 - final / straight) if straight > 0 else 0.0}


def scenario_points(m: dict[str, Any], points: float, r: dict[str, Any]) -> float:
    """The points of one run (its :func:`scenario_measure`) under the rubric section ``r``."""
    if m.get("outcome") == "success":
        if int(m.get("omega_sign_changes") or 0) > int(r["oscillation_limit"]):
            return points * (1.0 - float(r["oscillation_penalty"]))
        return points
    if m.get("outcome") == "timeout":
        return points * float(r["timeout_progress_credit"]) * float(m.get("progress") or 0.0)
    return 0.0


def points_of(item: dict[str, Any], spec: ItemSpec, section: dict[str, Any]) -> float | None:
    """A stored item's points under a new rubric section (``practica grades rescore``): a
    scenario's from its measure; None for the rest (their outcome is a fraction)."""
    m = item.get("measure")
    if isinstance(spec.check, ScenarioRef) and m:
        return scenario_points(m, spec.bonus or spec.points, section["scenarios"])
    return None


def steering_gate(ctx: GradeContext) -> str | None:
    """Why the node earns no scenario points (it does not steer toward a goal beside it), or None.

    See :func:`practica.checks.assignment3.steering_failure`: scenarios whose goal lies straight
    ahead of the start are solved by a robot that drives blind, so scenario points require the
    node to turn toward free goals on either side first (poses and bearings from the
    submission's seed). The node's own failure there (an exception, a hang) is said without its text.
    """
    ctx.progress("assignment 3: does the node steer toward its goal?")
    try:
        with varied_inputs(ctx.seed(registry.item_id(ctx.assignment, "steering"))), quiet_nodes():
            return a3.steering_failure(ctx.module)
    except NotImplementedError:
        return "your node still has a piece that is not implemented"
    except Exception as exc:  # noqa: BLE001 - the student's node failed on a goal beside it
        kind = getattr(root_cause(exc), "student_type", None)
        if kind is None:  # the grader's own side: a grader error on every scenario, and the instructor is told
            return (f"{GRADER_SIDE}the grader could not send your node a goal beside the robot ({type(exc).__name__}); "
                    "this is not your code's fault: tell your instructor")
        return f"your node failed when sent a goal beside the robot ({public_failure(kind)})"


def public_failure(kind: str | None) -> str:
    """A failure described without anything the student's code chose (message, file, line, class)."""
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


def scenario_feedback(v: dict[str, Any], points: float, r: dict[str, Any],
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
            earned = scenario_points({"outcome": outcome, "omega_sign_changes": osc}, points, r)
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
        final = v.get("final_distance") or 0.0
        progress = scenario_measure(v)["progress"]
        earned = scenario_points({"outcome": outcome, "progress": progress}, points, r)
        why = v.get("why") or "it did not get there"
        return earned, "fail", (
            f"did not reach the goal within {t:.0f} s: ended {final:.1f} m short, after covering "
            f"{100 * progress:.0f}% of the distance; {why}")
    if hidden:
        kind = v.get("error_type")
        what = "a piece is not implemented yet" if kind == "NotImplementedError" else public_failure(kind)
        return 0.0, "error", (f"your node failed in this hidden scenario: {what}. Its message, file and line are not "
                              "shown for hidden scenarios (they could carry the scenario's data): run your node on "
                              "the bundled scenarios, and by hand, to see where")
    return 0.0, "error", f"your node failed: {v.get('message') or 'an error (no message)'}"


__all__ = ["CHECKS", "Run", "bonus_gate", "check_run", "grade", "grade_checks", "grade_scenarios", "items", "points_of",
           "public_failure", "run_check", "run_one_scenario", "run_scenarios", "scenario_feedback", "scenario_item",
           "scenario_measure", "scenario_points", "scenario_run", "steering_gate"]
