"""The $f{} evaluator: exprtk-compatible maths, whitelisted, bounded and seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest

from practica.sim.loader.expressions import ExpressionError, evaluate, format_g, numeric_prefix


@pytest.mark.parametrize(
    ("expr", "expected"),
    [
        ("1+2*3", 7.0),
        ("(1+2)*3", 9.0),
        ("2^3", 8.0),
        ("2**3", 8.0),
        ("-2^2", -4.0),
        ("7 % 3", 1.0),
        ("-7 % 3", -1.0),  # C fmod
        ("10/4", 2.5),
        ("sin(pi/2)", 1.0),
        ("atan2(1, 1)*4", math.pi),
        ("sqrt(16) + abs(-2)", 6.0),
        ("floor(2.7) + ceil(2.1)", 5.0),
        ("round(2.5) + round(-2.5)", 0.0),  # half away from zero: 3 + -3
        ("min(3, 1, 2) + max(4, 5)", 6.0),
        ("pow(2, 10)", 1024.0),
        ("log(exp(2)) + log10(1000)", 5.0),
        ("deg2rad(180)", math.pi),
        ("1 < 2", 1.0),
        ("2 <= 1", 0.0),
        ("3 = 3", 1.0),
        ("3 <> 3", 0.0),
        ("1 and 0", 0.0),
        ("0 or 2", 1.0),
        ("not 0", 1.0),
        ("if(2 > 1, 10, 20)", 10.0),
        ("true + false", 1.0),
    ],
)
def test_expressions_compute_like_exprtk(expr: str, expected: float) -> None:
    assert evaluate(expr) == pytest.approx(expected)


def test_expressions_see_variables_by_bare_name() -> None:
    assert evaluate("-11 + X*2", {"X": 10.0}) == 9.0


def test_greenhouse_style_condition_with_or_and_if() -> None:
    cond = "if(iY<=3 or iY>=6, 1, 0)"
    assert [evaluate(cond, {"iY": float(i)}) for i in range(8)] == [1, 1, 1, 1, 0, 0, 1, 1]


def test_random_functions_are_deterministic_for_a_seed() -> None:
    a = [evaluate("rand() + unifrnd(2, 3) + randn()", rng=np.random.default_rng(7)) for _ in "xy"]
    b = [evaluate("rand() + unifrnd(2, 3) + randn()", rng=np.random.default_rng(7)) for _ in "xy"]
    c = evaluate("rand()", rng=np.random.default_rng(8))
    assert a == b
    assert c != evaluate("rand()", rng=np.random.default_rng(7))
    rng = np.random.default_rng(1)
    draws = [evaluate("rand()", rng=rng) for _ in range(200)]
    assert all(0.0 <= d < 1.0 for d in draws)
    assert all(2.0 <= evaluate("unifrnd(2, 3)", rng=rng) < 3.0 for _ in range(50))


@pytest.mark.parametrize(
    "expr",
    [
        "__import__('os').system('echo hi')",
        "().__class__.__bases__",
        "x.real",
        "open('/etc/passwd')",
        "eval('1')",
        "exec('1')",
        "lambda: 1",
        "[1, 2]",
        "'text'",
        "max(*x)",
        "f(1)",
        "a[0]",
        "(x := 3)",
    ],
)
def test_expressions_reject_everything_outside_the_whitelist(expr: str) -> None:
    with pytest.raises(ExpressionError):
        evaluate(expr, {"x": 1.0, "a": 1.0})


@pytest.mark.parametrize("expr", ["9**9**9", "10^400", "pow(10, 1000)", "2**99999", "1" * 5000])
def test_huge_numbers_are_refused_not_computed(expr: str) -> None:
    with pytest.raises(ExpressionError):
        evaluate(expr)


def test_overlong_and_deep_expressions_are_refused() -> None:
    with pytest.raises(ExpressionError):
        evaluate("1+" * 3000 + "1")
    with pytest.raises(ExpressionError):
        evaluate("-" * 200 + "1")
    assert evaluate("(" * 200 + "1" + ")" * 200) == 1.0  # parentheses alone cost nothing


def test_unknown_variable_is_named() -> None:
    with pytest.raises(ExpressionError, match="ROBOTS"):
        evaluate("ROBOTS * 2")


def test_domain_errors_give_nan_and_division_by_zero_inf_like_ieee() -> None:
    assert math.isnan(evaluate("sqrt(-1)"))
    assert evaluate("1/0") == math.inf
    assert evaluate("-1/0") == -math.inf


@pytest.mark.parametrize(
    ("value", "text"),
    [(0.1, "0.1"), (1e-5, "1e-05"), (123456789.0, "1.23457e+08"), (2.0, "2"), (-0.5, "-0.5")],
)
def test_results_print_like_c_percent_g(value: float, text: str) -> None:
    assert format_g(value) == text


def test_numeric_prefix_reads_like_a_stringstream() -> None:
    assert numeric_prefix("3.5") == 3.5
    assert numeric_prefix(" -2e3xyz") == -2000.0
    assert numeric_prefix("abc") is None
    assert numeric_prefix("") is None
