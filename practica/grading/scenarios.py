"""A student's node on a scenario, for any assignment that declares node scenarios.

One scenario on the one run loop (:func:`practica.nav.runner.run_scenario_with`): simulator,
clock and metrics in the grader's process; the student's node in its sandboxed child, bridged in
lockstep (or an in-process module, for tests). What comes back is plain JSON-safe data: the
metrics of :mod:`practica.nav.metrics` and, for a failure, what failed by kind (a hidden
scenario's feedback quotes no student text).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from practica.checks.drives import why_not_there
from practica.checks.framework import (
    close_node,
    quiet_nodes,
    raise_if_failed,
    root_cause,
    start_node,
)
from practica.course.registry import NodeSpec
from practica.nav.runner import controller_topics, run_scenario_with
from practica.nav.scenario import load_scenario

from .items import finite

DEFAULT_NODE = NodeSpec()


def run_scenario_remote(module: Any, path: Path, node: NodeSpec | None = None) -> dict[str, Any]:
    """Run ``module``'s node (as ``node`` declares it) on the scenario file ``path``; its metrics
    and outcome as JSON-safe data. A node that raises, hangs or exits ends the run as an error."""
    spec = node or DEFAULT_NODE
    scenario = load_scenario(path)
    held: dict[str, Any] = {}

    def wire(ctx: Any) -> Any:
        held["ctrl"] = start_node(module, ctx.create_node(spec.name), factory=spec.factory, **controller_topics(ctx))
        return held["ctrl"]

    def on_step(_ctx: Any, _controller: Any, _t: float) -> None:
        raise_if_failed(held.get("ctrl"))

    try:
        with quiet_nodes():  # the node's log lines are not the grader's output
            r = run_scenario_with(scenario, wire, on_step=on_step)
    finally:
        close_node(held.get("ctrl"))
    out = r.to_json(trajectory=False)
    root = getattr(r, "error", None)
    root = root_cause(root) if root is not None else None
    if r.outcome == "error" and root is not None and hasattr(root, "student_type"):
        out["message"] = str(root)
    if r.outcome == "error":  # what failed, by kind only (a hidden scenario's feedback quotes no student text)
        out["error_type"] = getattr(root, "student_type", None) or (type(root).__name__ if root is not None else None)
    if r.outcome == "timeout":
        out["why"] = why_not_there(r, tolerance=scenario.tolerance)
    out["description"] = scenario.description
    return finite(out)


__all__ = ["run_scenario_remote"]
