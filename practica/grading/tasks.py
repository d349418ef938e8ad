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
    """(label, px, py): the static obstacle whose boundary is closest to (x, y), and that point."""
    best = (math.inf, "an obstacle", x, y)

    def consider(label: str, ax: float, ay: float, bx: float, by: float) -> None:
        nonlocal best
        dx, dy = bx - ax, by - ay
        den = dx * dx + dy * dy
        t = 0.0 if den <= 0 else max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / den))
        px, py = ax + t * dx, ay + t * dy
        d = math.hypot(x - px, y - py)
        if d < best[0]:
            best = (d, label, px, py)

    for w in spec.walls:
        consider("a wall", w.x0, w.y0, w.x1, w.y1)
    for b in spec.blocks:
        label = b.class_name or b.name or "block"
        label = "the " + label.split("_")[0].replace("-", " ") if label else "a block"
        c, s = math.cos(b.pose.yaw), math.sin(b.pose.yaw)
        pts = [(b.pose.x + c * p[0] - s * p[1], b.pose.y + s * p[0] + c * p[1]) for p in b.footprint]
        for (ax, ay), (bx, by) in zip(pts, pts[1:] + pts[:1], strict=False):
            consider(label, ax, ay, bx, by)
    for g in spec.grids:
        occ = g.occupied()
        if occ.any():
            import numpy as np

            rows, cols = np.nonzero(occ)
            cx = g.x_min + (cols + 0.5) * g.resolution
            cy = g.y_min + (rows + 0.5) * g.resolution
            i = int(np.argmin(np.hypot(cx - x, cy - y)))
            d = float(math.hypot(cx[i] - x, cy[i] - y)) - 0.5 * g.resolution
            if d < best[0]:
                best = (d, "a wall of the map", float(cx[i]), float(cy[i]))
    return best[1], best[2], best[3]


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
