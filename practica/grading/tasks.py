"""The functions the grader runs *inside* the sandbox child (``practica.grading.tasks:NAME``).

Each takes and returns JSON only. They import the student's module themselves, so a student's
module that runs forever or crashes at import time fails inside the child, not in the grader.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import warnings
from pathlib import Path
from typing import Any


def _quiet() -> contextlib.ExitStack:
    """Silence node logs and warnings: the grader reports results, not the controller's chatter."""
    stack = contextlib.ExitStack()
    stack.enter_context(warnings.catch_warnings())
    warnings.simplefilter("ignore")
    logging.disable(logging.WARNING)
    stack.callback(logging.disable, logging.NOTSET)
    stack.enter_context(contextlib.redirect_stdout(io.StringIO()))
    return stack


def _finite(value: Any) -> Any:
    """JSON-safe copy: inf / nan -> None (strict JSON has neither)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        try:
            return _finite(value.item())
        except (TypeError, ValueError):
            return repr(value)
    if value is None or isinstance(value, (str, int, bool)):
        return value
    return repr(value)


# --- Assignment 3: the behavioural checks -------------------------------------------------------
def a3_import(module_path: str) -> list[str]:
    """Import the student's module once; its public names (a failure here fails every A3 item)."""
    from practica.checks import assignment3 as a3

    with _quiet():
        module = a3.load_module(module_path)
    return sorted(n for n in vars(module) if not n.startswith("_"))


def a3_check_keys() -> list[str]:
    """Keys of every check ``run_all`` runs, in its order (bug checks 1-10, then the drives)."""
    from practica.checks import assignment3 as a3

    return [fn.__name__.removeprefix("check_") for fn in (*a3.BUG_CHECKS.values(), *a3.DRIVE_CHECKS)]


def a3_checks(module_path: str, keys: list[str] | None = None) -> list[dict[str, Any]]:
    """Run the Assignment 3 checks on the student's file; ``keys`` None means all (``run_all``)."""
    from practica.checks import assignment3 as a3

    with _quiet():
        module = a3.load_module(module_path)
        if keys is None:
            results = a3.run_all(module)
        else:
            by_key = {fn.__name__.removeprefix("check_"): fn for fn in (*a3.BUG_CHECKS.values(), *a3.DRIVE_CHECKS)}
            results = [by_key[k](module) for k in keys]
    return [_finite({"key": r.key, "title": r.title, "bug": r.bug, "status": r.status, "message": r.message,
                     "details": r.details, "seconds": r.seconds}) for r in results]


# --- Assignment 3: one scenario -------------------------------------------------------------------
def _obstacle_near(spec: Any, x: float, y: float) -> tuple[str, float, float]:
    """(label, px, py): the obstacle whose boundary is closest to the point (x, y), and that point
    (:class:`practica.nav.metrics.Obstacles`, the metrics' own obstacle set). A run's result
    already carries this for its collision (``RunResult.hit``); this is for a bare world and point."""
    import numpy as np

    from practica.nav.metrics import Obstacles
    from practica.sim.simulator import Simulator

    sim = Simulator(spec)
    dot = np.array([(x - 1e-3, y - 1e-3), (x + 1e-3, y - 1e-3), (x + 1e-3, y + 1e-3), (x - 1e-3, y + 1e-3)])
    near = Obstacles(sim, next(iter(sim.vehicles), None), horizon=math.inf).nearest(dot)
    return ("an obstacle", x, y) if near is None else (near.label, near.point[0], near.point[1])


def a3_scenario(module_path: str, scenario_path: str) -> dict[str, Any]:
    """Run the student's controller on one scenario (the one run loop, practica.nav.runner): its
    metrics, the final pose and, on a collision, what was hit (``hit``: label and point)."""
    from practica.nav.runner import run_scenario
    from practica.nav.scenario import load_scenario

    scenario = load_scenario(scenario_path)
    with _quiet():
        result = run_scenario(Path(module_path), scenario)
    out = result.to_json(trajectory=False)
    traj = result.trajectory
    if len(traj):
        out["final_pose"] = [float(v) for v in traj[-1, 1:4]]
    out["description"] = scenario.description
    return _finite(out)


# --- Assignment 1 ---------------------------------------------------------------------------------
def a1_check(answers_path: str, world: str = "demo_1robot", ignore_nodes: list[str] | None = None) -> dict[str, Any]:
    """Check the topic table against the graph of ``world`` as the simulator backend builds it."""
    import practica.node as pn
    from practica.checks import assignment1 as a1

    with _quiet():
        ctx = pn.Context("sim", world=world)
        try:
            ctx.spin_for(0.2)
            graph = ctx.graph()
        finally:
            ctx.shutdown()
        report = a1.check_file(answers_path, graph, ignore_nodes=ignore_nodes or ())
    return {"ok": report.ok, "score": report.score, "checked": report.checked_topics,
            "correct": report.correct_topics, "text": str(report),
            "problems": [{"kind": p.kind, "topic": p.topic, "message": p.message} for p in report.problems]}


__all__ = ["a1_check", "a3_check_keys", "a3_checks", "a3_import", "a3_scenario"]
