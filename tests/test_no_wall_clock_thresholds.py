"""The project's rule, enforced: no test asserts on how long something took by the wall clock.

A threshold on wall time fails on a loaded machine and passes on a broken fast one; performance
is a figure printed by a bench/ script, and behaviour in time is asserted on simulated time or a
fake clock. This reads every test module (AST, no import) and fails on an ``assert`` comparing a
duration measured with ``time.time``/``monotonic``/``perf_counter`` (their ``_ns`` forms
too) against anything not measured so (a constant, a budget).

Allowed: waiting loops (``while time.monotonic() < deadline``: not assertions); comparing two
clocks at one instant (``abs(ctx.now() - time.time()) < 1``: which clock, not how long); and an
assert whose line says ``# a hang, not a threshold`` (a bound an order of magnitude above any
normal run, catching a grader held by a 60 s stall).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from .conftest import TESTS_DIR

HANG_GUARD = "# a hang, not a threshold"
WALL_CLOCKS = {"time", "monotonic", "perf_counter", "time_ns", "monotonic_ns", "perf_counter_ns"}


def _is_wall_call(node: ast.AST) -> bool:
    """``time.monotonic()`` and friends (also imported bare: ``perf_counter()``)."""
    if not isinstance(node, ast.Call) or node.args:
        return False
    f = node.func
    if isinstance(f, ast.Attribute):
        return f.attr in WALL_CLOCKS and isinstance(f.value, ast.Name) and f.value.id == "time"
    return isinstance(f, ast.Name) and f.id in WALL_CLOCKS - {"time"}


class _Scope:
    """Which names of one function hold wall-clock readings or durations derived from them."""

    def __init__(self, fn: ast.AST):
        self.readings: set[str] = set()   # t0 = time.perf_counter()
        self.durations: set[str] = set()  # elapsed = time.perf_counter() - t0, ratio = d / w
        pairs = list(self._assignments(fn))
        changed = True
        while changed:
            changed = False
            for name, value in pairs:
                if name not in self.readings and self._reading(value):
                    self.readings.add(name)
                    changed = True
                elif name not in self.durations and self.duration(value):
                    self.durations.add(name)
                    changed = True

    @staticmethod
    def _assignments(fn: ast.AST):
        for node in ast.walk(fn):
            if isinstance(node, ast.Assign):
                for target in node.targets:
                    if isinstance(target, ast.Name):
                        yield target.id, node.value
                    elif (isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple)
                          and len(target.elts) == len(node.value.elts)):
                        for t, v in zip(target.elts, node.value.elts, strict=True):
                            if isinstance(t, ast.Name):
                                yield t.id, v
            elif isinstance(node, ast.AnnAssign | ast.NamedExpr) and node.value is not None:
                if isinstance(node.target, ast.Name):
                    yield node.target.id, node.value

    def _reading(self, node: ast.AST) -> bool:
        return _is_wall_call(node) or (isinstance(node, ast.Name) and node.id in self.readings)

    def duration(self, node: ast.AST) -> bool:
        """An expression holding a wall-clock duration: a difference with a reading in it, or a
        name or arithmetic built from one."""
        for sub in ast.walk(node):
            if isinstance(sub, ast.Name) and sub.id in self.durations:
                return True
            if (isinstance(sub, ast.BinOp) and isinstance(sub.op, ast.Sub)
                    and self._reading(sub.left) and self._reading(sub.right)):
                return True  # reading - reading; reading - other clock is an instant's offset
        return False

    def wall(self, node: ast.AST) -> bool:
        return self.duration(node) or any(self._reading(s) for s in ast.walk(node))


def wall_clock_thresholds(source: str, filename: str = "<test>") -> list[str]:
    """``file:line`` of every assert comparing a wall-clock duration with something else."""
    tree = ast.parse(source, filename)
    lines = source.splitlines()
    found = []
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        scope = _Scope(fn)
        for node in ast.walk(fn):
            if not isinstance(node, ast.Assert) or HANG_GUARD in lines[node.lineno - 1]:
                continue
            for cmp in ast.walk(node.test):
                if not isinstance(cmp, ast.Compare):
                    continue
                operands = [cmp.left, *cmp.comparators]
                if (any(scope.duration(o) for o in operands)
                        and any(not scope.wall(o) for o in operands)):
                    found.append(f"{filename}:{node.lineno}")
                    break
    return sorted(set(found), key=lambda s: int(s.rsplit(":", 1)[1]))


def test_the_checker_catches_the_shapes_the_suite_used_to_have():
    caught = wall_clock_thresholds("""
import time
from time import perf_counter
def test_a():
    t0 = time.perf_counter()
    run()
    assert time.perf_counter() - t0 < 0.5
def test_b():
    t0 = time.monotonic()
    elapsed = time.monotonic() - t0
    assert 0.45 <= elapsed < 1.5, elapsed
def test_c():
    t0, s0 = time.perf_counter(), now()
    ratio = (now() - s0) / (time.perf_counter() - t0)
    assert 0.6 < ratio < 1.3
def test_d(budget_us=200.0):
    t0 = perf_counter()
    per = (perf_counter() - t0) / 20 * 1e6
    assert per < budget_us, per
""")
    assert caught == ["<test>:7", "<test>:11", "<test>:15", "<test>:19"]


def test_the_checker_allows_waiting_loops_and_simulated_time():
    assert wall_clock_thresholds("""
import time
def test_ok(ctx):
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not done():
        time.sleep(0.01)
    t0 = ctx.now()
    assert not ctx.spin_until(lambda: False, 0.5)
    assert ctx.now() - t0 >= 0.5
    assert time.monotonic() < deadline
    assert abs(ctx.now() - time.time()) < 1.0
    t1 = time.monotonic()
    assert time.monotonic() - t1 < 99  # a hang, not a threshold
""") == []


@pytest.mark.parametrize("path", sorted(p.relative_to(TESTS_DIR).as_posix()
                                        for p in TESTS_DIR.rglob("*.py") if "data" not in p.parts))
def test_no_test_asserts_on_wall_clock_time(path):
    file = TESTS_DIR / path
    assert wall_clock_thresholds(file.read_text(), path) == [], (
        "a wall-clock threshold: measure it in a bench/ script, or assert on simulated time")


def test_every_test_module_is_checked():
    assert len(list(Path(TESTS_DIR).rglob("test_*.py"))) > 40
