"""A toy Assignment 4, registered in one place: this course plugin (``practica grade --course``).

It proves that an assignment is data: the grader, the rubric, the batch gradebook's columns and the
sandbox protocol learn it from this one :func:`register` call, with no change to practica. The
student hands in ``assignment4/toy.py`` with

- ``clamp(x, lo, hi)``: a pure function, checked on inputs the grader chooses (varied by the
  submission's seed: the same submission meets the same inputs);
- ``create_controller(node, ...)``: a go-to-goal node, driven on the bundled ``open_field`` scenario.
"""

from __future__ import annotations

import math
from typing import Any

from practica.checks.framework import Fail, check, varied_inputs, vary
from practica.course.registry import Assignment, ItemSpec, NodeSpec, item_id, register
from practica.grading.items import GradeContext, Item, ScenarioRef, finite, item_of, scenario_items
from practica.grading.scenarios import run_scenario_remote


@check("clamp", "clamp(x, lo, hi) keeps x within [lo, hi]")
def check_clamp(m: Any) -> tuple[str, dict]:
    """Below, inside and above the interval, at bounds the grader draws."""
    lo = vary(-1.0, -5.0, 0.0)
    hi = vary(2.0, 0.5, 5.0)
    cases = [(lo - vary(1.5, 0.1, 3.0), lo), ((lo + hi) / 2, (lo + hi) / 2), (hi + vary(0.5, 0.1, 3.0), hi)]
    for x, want in cases:
        got = float(m.clamp(x, lo, hi))
        if not math.isclose(got, want, abs_tol=1e-9):
            raise Fail(f"clamp({x:.3g}, {lo:.3g}, {hi:.3g}) gave {got:.3g}, expected {want:.3g}",
                       inputs=[x, lo, hi])
    return "clamps below, inside and above", {"inputs": [c[0] for c in cases] + [lo, hi]}


def items(section: dict[str, Any], scenarios: list[ScenarioRef]) -> list[ItemSpec]:
    return [ItemSpec(item_id("assignment4", "check", "clamp"), "clamp", float(section["clamp_points"]),
                     check=check_clamp)] + scenario_items(scenarios, section)


def grade(ctx: GradeContext) -> list[Item]:
    out = []
    for spec in ctx.items:
        if isinstance(spec.check, ScenarioRef):
            run = run_scenario_remote(ctx.module, spec.check.path, ctx.assignment.node)
            ok = run["outcome"] == "success"
            out.append(item_of(spec, ctx.assignment.key, spec.points if ok else 0.0, "pass" if ok else "fail",
                               f"{run['outcome']} in {run['time']:.1f} s"))
            continue
        with varied_inputs(ctx.seed(spec.id)):
            r = spec.check(ctx.module)
        out.append(item_of(spec, ctx.assignment.key, spec.points if r.passed else 0.0, r.status, r.message,
                           details=finite(r.details)))
    return out


register(Assignment(
    key="assignment4", prefix="a4", title="Toy: a clamp and a go-to-goal node",
    student_files=("assignment4/toy.py",), code_files=("assignment4/toy.py",),
    module="assignment4/toy.py", grade=grade, items=items,
    node=NodeSpec(name="toy_nav", factory="create_controller", state={"goal": "pair"}),
    scenarios=("open_field",),
    rubric={"clamp_points": 3, "scenarios": {"points": 5, "graded": ["open_field"], "bonus": [], "bonus_points": 0}},
))
