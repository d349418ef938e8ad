"""A small, safe evaluator for MVSim's ``$f{...}`` math expressions.

MVSim hands these to exprtk. World files come from anywhere (students share them), so we never
``eval`` them: the text is parsed with :mod:`ast` and only a whitelist of node types, names and
functions is interpreted, all in floating point (so ``9**9**9`` is a float overflow we refuse, not
a big-integer computation that freezes the kernel). Random functions draw from the caller's seeded
``numpy.random.Generator`` so a world is reproducible for a given seed.

exprtk syntax we accept on top of Python's: ``^`` for power, ``=`` / ``<>`` for equality and
inequality, ``if(cond, a, b)``, ``and`` / ``or`` / ``not``, ``true`` / ``false``.
"""

from __future__ import annotations

import ast
import math
import re
from collections.abc import Callable, Mapping

import numpy as np

from .limits import MAX_EXPRESSION_DEPTH as MAX_DEPTH
from .limits import MAX_EXPRESSION_LENGTH
from .limits import MAX_EXPRESSION_TERMS as MAX_NODES


class ExpressionError(ValueError):
    """An expression that cannot be evaluated (syntax, unknown name, forbidden construct...)."""


def _round_half_away(x: float) -> float:
    """exprtk's round(): halves go away from zero (Python's round() goes to even)."""
    return float(math.copysign(math.floor(abs(x) + 0.5), x))


def _nan_on_domain_error(fn: Callable[..., float]) -> Callable[..., float]:
    """exprtk returns NaN for sqrt(-1), log(0)... ; Python raises. Keep exprtk's behaviour."""

    def wrapped(*args: float) -> float:
        try:
            return float(fn(*args))
        except ValueError:
            return math.nan
        except OverflowError:
            return math.inf

    return wrapped


def _if(cond: float, a: float, b: float) -> float:
    return a if cond != 0 else b


_PURE_FUNCTIONS: dict[str, tuple[Callable[..., float], int | None]] = {
    # name: (function, number of arguments or None for 1+ (variadic))
    "sin": (_nan_on_domain_error(math.sin), 1),
    "cos": (_nan_on_domain_error(math.cos), 1),
    "tan": (_nan_on_domain_error(math.tan), 1),
    "asin": (_nan_on_domain_error(math.asin), 1),
    "acos": (_nan_on_domain_error(math.acos), 1),
    "atan": (_nan_on_domain_error(math.atan), 1),
    "atan2": (_nan_on_domain_error(math.atan2), 2),
    "sinh": (_nan_on_domain_error(math.sinh), 1),
    "cosh": (_nan_on_domain_error(math.cosh), 1),
    "tanh": (_nan_on_domain_error(math.tanh), 1),
    "sqrt": (_nan_on_domain_error(math.sqrt), 1),
    "abs": (_nan_on_domain_error(abs), 1),
    "exp": (_nan_on_domain_error(math.exp), 1),
    "log": (_nan_on_domain_error(math.log), 1),
    "log10": (_nan_on_domain_error(math.log10), 1),
    "floor": (_nan_on_domain_error(math.floor), 1),
    "ceil": (_nan_on_domain_error(math.ceil), 1),
    "round": (_nan_on_domain_error(_round_half_away), 1),
    "hypot": (_nan_on_domain_error(math.hypot), 2),
    "deg2rad": (_nan_on_domain_error(math.radians), 1),
    "rad2deg": (_nan_on_domain_error(math.degrees), 1),
    "sgn": (lambda x: float((x > 0) - (x < 0)), 1),
    "min": (lambda *a: float(min(a)), None),
    "max": (lambda *a: float(max(a)), None),
    "pow": (lambda a, b: _power(a, b), 2),
    "_if": (_if, 3),
}

CONSTANTS: dict[str, float] = {
    "pi": math.pi,
    "e": math.e,
    "inf": math.inf,
    "true": 1.0,
    "false": 0.0,
}

FUNCTION_NAMES = frozenset([*_PURE_FUNCTIONS, "rand", "unifrnd", "randn", "randomize"]) - {
    "_if"
} | {"if"}


def _power(a: float, b: float) -> float:
    """a**b in floating point, refusing results too large for a double (a DoS guard)."""
    if a == 0.0 or b == 0.0 or a == 1.0:
        return math.pow(a, b) if not (a == 0.0 and b < 0) else math.inf
    if abs(a) != 1.0 and math.isfinite(b) and abs(b) * math.log10(abs(a)) > 308.5:
        raise ExpressionError(f"result of {a:g}^{b:g} is too large")
    try:
        return math.pow(a, b)
    except ValueError:
        return math.nan
    except OverflowError as exc:
        raise ExpressionError(f"result of {a:g}^{b:g} is too large") from exc


def _div(a: float, b: float) -> float:
    if b == 0.0:
        if a == 0.0 or math.isnan(a):
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)
    return a / b


def _mod(a: float, b: float) -> float:
    if b == 0.0:
        return math.nan
    return math.fmod(a, b)


_BINOPS: dict[type, Callable[[float, float], float]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: _div,
    ast.Mod: _mod,
    ast.Pow: _power,
    # exprtk's '|' and '&' are logical or / and:
    ast.BitOr: lambda a, b: float(a != 0 or b != 0),
    ast.BitAnd: lambda a, b: float(a != 0 and b != 0),
}

_COMPARE: dict[type, Callable[[float, float], bool]] = {
    ast.Eq: lambda a, b: a == b,
    ast.NotEq: lambda a, b: a != b,
    ast.Lt: lambda a, b: a < b,
    ast.LtE: lambda a, b: a <= b,
    ast.Gt: lambda a, b: a > b,
    ast.GtE: lambda a, b: a >= b,
}

_SINGLE_EQ = re.compile(r"(?<![<>!=:])=(?!=)")
_IF_CALL = re.compile(r"\bif\s*\(")


def _to_python_syntax(expr: str) -> str:
    """Rewrite the exprtk spellings we support into Python-parsable text."""
    s = expr.replace("<>", "!=").replace("&&", " and ").replace("||", " or ")
    s = s.replace("^", "**")
    s = _SINGLE_EQ.sub("==", s)
    s = _IF_CALL.sub("_if(", s)
    return s


class _Evaluator:
    def __init__(self, variables: Mapping[str, float], rng: np.random.Generator):
        self.variables = variables
        self.rng = rng
        self.visited = 0

    def visit(self, node: ast.AST, depth: int = 0) -> float:
        if depth > MAX_DEPTH:
            raise ExpressionError("expression is nested too deeply")
        self.visited += 1  # counted here, not by a separate ast.walk: half the cost
        if self.visited > MAX_NODES:
            raise ExpressionError(f"expression has more than {MAX_NODES} terms")
        d = depth + 1
        if isinstance(node, ast.Expression):
            return self.visit(node.body, d)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise ExpressionError(f"only numbers are allowed, not {node.value!r}")
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id in self.variables:
                return float(self.variables[node.id])
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            raise ExpressionError(f"unknown variable '{node.id}'")
        if isinstance(node, ast.BinOp):
            op = _BINOPS.get(type(node.op))
            if op is None:
                raise ExpressionError(f"operator {type(node.op).__name__} is not allowed")
            return op(self.visit(node.left, d), self.visit(node.right, d))
        if isinstance(node, ast.UnaryOp):
            v = self.visit(node.operand, d)
            if isinstance(node.op, ast.USub):
                return -v
            if isinstance(node.op, ast.UAdd):
                return v
            if isinstance(node.op, ast.Not):
                return float(v == 0)
            raise ExpressionError(f"operator {type(node.op).__name__} is not allowed")
        if isinstance(node, ast.BoolOp):
            values = [self.visit(v, d) != 0 for v in node.values]
            result = all(values) if isinstance(node.op, ast.And) else any(values)
            return float(result)
        if isinstance(node, ast.Compare):
            left = self.visit(node.left, d)
            for op, comp in zip(node.ops, node.comparators, strict=True):
                fn = _COMPARE.get(type(op))
                if fn is None:
                    raise ExpressionError(f"comparison {type(op).__name__} is not allowed")
                right = self.visit(comp, d)
                if not fn(left, right):
                    return 0.0
                left = right
            return 1.0
        if isinstance(node, ast.Call):
            return self._call(node, d)
        raise ExpressionError(f"'{type(node).__name__}' is not allowed in an expression")

    def _call(self, node: ast.Call, depth: int) -> float:
        if not isinstance(node.func, ast.Name):
            raise ExpressionError("only calls of plain function names are allowed")
        if node.keywords:
            raise ExpressionError("keyword arguments are not allowed")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise ExpressionError("starred arguments are not allowed")
        name = node.func.id
        args = [self.visit(a, depth) for a in node.args]
        shown = "if" if name == "_if" else name

        def need(n: int) -> None:
            if len(args) != n:
                raise ExpressionError(f"{shown}() takes {n} argument(s), got {len(args)}")

        if name == "rand":
            need(0)
            return float(self.rng.random())
        if name == "randn":
            need(0)
            return float(self.rng.standard_normal())
        if name == "unifrnd":
            need(2)
            return float(self.rng.uniform(args[0], args[1]))
        if name == "randomize":
            # MVSim re-seeds its global generator; we re-seed the load's generator in place.
            need(1)
            if not math.isfinite(args[0]):
                raise ExpressionError("randomize() needs a finite seed")
            fresh = np.random.default_rng(abs(int(args[0])))
            self.rng.bit_generator.state = fresh.bit_generator.state
            return 0.0
        entry = _PURE_FUNCTIONS.get(name)
        if entry is None:
            raise ExpressionError(f"unknown function '{shown}'")
        fn, nargs = entry
        if nargs is None:
            if not args:
                raise ExpressionError(f"{shown}() needs at least one argument")
        else:
            need(nargs)
        return float(fn(*args))


def evaluate(
    expr: str,
    variables: Mapping[str, float] | None = None,
    rng: np.random.Generator | None = None,
) -> float:
    """Evaluate an MVSim/exprtk math expression.

    ``variables`` are the numeric world variables (bare names inside the expression). ``rng``
    feeds rand(), unifrnd(a, b) and randn(); without one a fixed seed 0 generator is used so the
    result is still deterministic. Raises :class:`ExpressionError` on anything not whitelisted.
    """
    if len(expr) > MAX_EXPRESSION_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_EXPRESSION_LENGTH} characters")
    text = _to_python_syntax(expr.strip())
    if not text:
        raise ExpressionError("empty expression")
    try:
        tree = ast.parse(text, mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        raise ExpressionError(f"syntax error in expression '{expr}'") from exc
    evaluator = _Evaluator(variables or {}, rng if rng is not None else np.random.default_rng(0))
    try:
        return evaluator.visit(tree)
    except ExpressionError as exc:
        raise ExpressionError(f"{exc} (in '{expr}')") from None
    except (OverflowError, RecursionError) as exc:
        raise ExpressionError(f"cannot evaluate '{expr}': {exc}") from exc


def format_g(value: float) -> str:
    """Format a number the way C's printf("%g") does (MVSim prints $f{} results so)."""
    if math.isnan(value):
        return "nan" if math.copysign(1.0, value) > 0 else "-nan"
    return f"{value:g}"  # same as C printf("%g")


_NUMBER_PREFIX = re.compile(
    r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)", re.IGNORECASE
)


def numeric_prefix(text: str) -> float | None:
    """The number a C++ ``stringstream >> double`` would read from ``text``, or None.

    MVSim exposes to expressions only the variables whose value starts with a number.
    """
    m = _NUMBER_PREFIX.match(text)
    if not m:
        return None
    try:
        return float(m.group(0))
    except ValueError:
        return None
