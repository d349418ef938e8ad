"""Grader-side helpers that involve no student code: Assignment 1's graph check (the student's
answers are data) and naming what a robot hit in a scenario."""

from __future__ import annotations

import contextlib
import io
import logging
import math
import warnings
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


# --- Assignment 3: what a robot hit ----------------------------------------------------------------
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


__all__ = ["a1_check"]
