"""MVSim's text substitution: ``${var}``, ``${var|default}``, ``$env{VAR}``, ``$(cmd)``, ``$f{expr}``.

MVSim substitutes at two moments, and so do we:

* :func:`expand_variables` runs over the *whole text* of an included file before it is parsed as
  XML (``mvsim::parse_variables`` in ``xml_utils.cpp``): only ``${var}`` / ``${var|default}``,
  looked up in the include's variables, then the environment, then the default; some names
  (``NAME``, ``PARENT_NAME``) are kept for later because the vehicle/sensor is not named yet.
* :func:`parse_value` runs over each value MVSim reads (``mvsim::parse`` in ``parse_utils.cpp``):
  up to 10 passes of ``${var}``, ``$env{VAR}``, ``$(cmd)`` and ``$f{expr}`` until nothing changes.

``$(cmd)`` runs a program: a world file found on the internet must not be able to do that, so it
is refused unless the caller passes ``allow_shell=True``.

Substitution can multiply text (a variable used twice in its own next definition doubles at each
step), so every replacement's cost, the text it produces, is charged to the load's
:class:`~.limits.Budget`; a text longer than MAX_TEXT_LENGTH or more than MAX_REPLACEMENTS
replacements in one text are errors too. The work done before a refusal is thus bounded.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
from collections.abc import Collection, Mapping

import numpy as np

from .expressions import ExpressionError, evaluate, format_g, numeric_prefix
from .limits import (
    EXPRESSION_CHARS,
    MAX_REFERENCE_LENGTH,
    MAX_REPLACEMENTS,
    MAX_TEXT_LENGTH,
    SUBSTITUTION_WORK,
    Budget,
    fresh_budget,
)

MAX_PASSES = 10
SHELL_TIMEOUT_S = 10.0
# Cost, in the characters of SUBSTITUTION_WORK, of one Python-level step (a brace visited while
# matching nested ``${...}``, a variable inspected for $f{}): about what copying that many
# characters costs.
PYTHON_STEP_COST = 200


class SubstitutionError(ValueError):
    """A substitution that cannot be done (unknown variable, unbalanced braces, refused shell...)."""


_BRACE = re.compile(r"[{}]")


def _find_closing(text: str, pos: int, budget: Budget) -> int:
    """Index of the brace closing the one just before ``pos``, honouring nesting; -1 if none.

    Looks at most MAX_REFERENCE_LENGTH characters ahead, so a hostile text full of braces costs
    a bounded amount per reference.
    """
    stop = min(len(text), pos + MAX_REFERENCE_LENGTH)
    first_close = text.find("}", pos, stop)
    if first_close >= 0 and text.find("{", pos, first_close) < 0:
        return first_close  # the common case: no nested braces, found at C speed
    depth, visited = 1, 0
    for m in _BRACE.finditer(text, pos, stop):
        visited += 1
        if m.group() == "{":
            depth += 1
        else:
            depth -= 1
            if depth == 0:
                budget.charge(SUBSTITUTION_WORK, PYTHON_STEP_COST * visited)
                return m.start()
    budget.charge(SUBSTITUTION_WORK, PYTHON_STEP_COST * visited)
    if stop < len(text):
        raise SubstitutionError(
            f"no '}}' closes the '${{' at column {pos - 2} within {MAX_REFERENCE_LENGTH} characters"
        )
    return -1


def _check_growth(text: str, count: int, budget: Budget) -> None:
    if count > MAX_REPLACEMENTS:
        raise SubstitutionError(
            f"more than {MAX_REPLACEMENTS} substitutions in one text (a variable that refers to "
            "itself?)"
        )
    if len(text) > MAX_TEXT_LENGTH:
        raise SubstitutionError(
            f"text grew beyond the limit of {MAX_TEXT_LENGTH} characters during substitution"
        )
    budget.charge(SUBSTITUTION_WORK, len(text))


def expand_variables(
    text: str,
    variables: Mapping[str, str],
    *,
    retain: Collection[str] = (),
    env_fallback: bool = True,
    budget: Budget | None = None,
) -> str:
    """Replace every ``${name}`` / ``${name|default}`` in ``text``.

    Lookup order: ``variables``, then (with ``env_fallback``) the process environment, then the
    default. A name in ``retain`` is left untouched. Replacement text is scanned again, so
    defaults and values may themselves contain ``${...}``. An unknown name without default
    raises :class:`SubstitutionError` naming it, as MVSim does. Costs are charged to ``budget``
    (the load's; a fresh one if None).
    """
    budget = fresh_budget(budget)
    count = 0
    search_from = 0
    while True:
        start = text.find("${", search_from)
        if start < 0:
            return text
        end = _find_closing(text, start + 2, budget)
        if end < 0:
            raise SubstitutionError(f"cannot find the '}}' closing '${{' at column {start}")
        inner = text[start + 2 : end]
        name, bar, default = inner.partition("|")
        if name in retain:
            search_from = start + 2
            continue
        if name in variables:
            value = variables[name]
        elif env_fallback and name in os.environ:
            value = os.environ[name]
        elif bar and default != "":
            value = default
        else:
            known = ", ".join(sorted(variables))
            raise SubstitutionError(f"undefined variable ${{{name}}} (known variables: {known})")
        text = text[:start] + value + text[end + 1 :]
        # Everything before ``start`` is settled (only retained names are left there); only a '$'
        # just before the value can pair with a '{' the value starts with.
        search_from = max(0, start - 1)
        count += 1
        _check_growth(text, count, budget)


def _expand_env(text: str, budget: Budget) -> str:
    count = 0
    while True:
        start = text.find("$env{")
        if start < 0:
            return text
        end = text.find("}", start + 5)
        if end < 0:
            raise SubstitutionError(f"cannot find the '}}' closing '$env{{' at column {start}")
        name = text[start + 5 : end]
        if name not in os.environ:
            raise SubstitutionError(f"undefined environment variable $env{{{name}}}")
        text = text[:start] + os.environ[name] + text[end + 1 :]
        count += 1
        _check_growth(text, count, budget)


def _run_command(cmd: str) -> str:
    try:
        args = shlex.split(cmd)
    except ValueError as exc:
        raise SubstitutionError(f"cannot split command $({cmd}): {exc}") from exc
    if not args:
        raise SubstitutionError("empty command in $()")
    try:
        done = subprocess.run(
            args, capture_output=True, text=True, timeout=SHELL_TIMEOUT_S, check=False
        )
    except (OSError, subprocess.SubprocessError) as exc:
        raise SubstitutionError(f"cannot run $({cmd}): {exc}") from exc
    if done.returncode != 0:
        raise SubstitutionError(f"command $({cmd}) failed with exit code {done.returncode}")
    return done.stdout.strip().replace("\r", "").replace("\n", "")


def _expand_commands(text: str, allow_shell: bool, budget: Budget) -> str:
    count = 0
    while True:
        start = text.find("$(")
        if start < 0:
            return text
        end = text.find(")", start + 2)
        if end < 0:
            raise SubstitutionError(f"cannot find the ')' closing '$(' at column {start}")
        cmd = text[start + 2 : end]
        if not allow_shell:
            raise SubstitutionError(
                f"refusing to run the shell command $({cmd}); pass allow_shell=True to "
                "load_world() if you trust this world file"
            )
        text = text[:start] + _run_command(cmd) + text[end + 1 :]
        count += 1
        _check_growth(text, count, budget)


def numeric_variables(variables: Mapping[str, str]) -> dict[str, float]:
    """The variables an expression can see: those whose value starts with a number."""
    out: dict[str, float] = {}
    for k, v in variables.items():
        num = numeric_prefix(v)
        if num is not None:
            out[k] = num
    return out


def _expand_math(
    text: str, variables: Mapping[str, str], rng: np.random.Generator, budget: Budget
) -> str:
    count = 0
    numeric: dict[str, float] | None = None
    while True:
        start = text.find("$f{")
        if start < 0:
            return text
        end = text.find("}", start + 3)
        if end < 0:
            raise SubstitutionError(f"cannot find the '}}' closing '$f{{' at column {start}")
        if numeric is None:
            budget.charge(SUBSTITUTION_WORK, PYTHON_STEP_COST * len(variables))
            numeric = numeric_variables(variables)
        expr = text[start + 3 : end]
        budget.charge(EXPRESSION_CHARS, len(expr))
        try:
            value = evaluate(expr, numeric, rng)
        except ExpressionError as exc:
            raise SubstitutionError(str(exc)) from exc
        text = text[:start] + format_g(value) + text[end + 1 :]
        count += 1
        _check_growth(text, count, budget)


def parse_value(
    text: str,
    variables: Mapping[str, str],
    *,
    rng: np.random.Generator | None = None,
    allow_shell: bool = False,
    budget: Budget | None = None,
) -> str:
    """Fully substitute one value the way ``mvsim::parse`` does (up to 10 passes).

    Superset of MVSim: ``${var|default}`` is also understood here (MVSim only understands it in
    included files' text, where it has been replaced already anyway).
    """
    if "$" not in text:
        return text
    budget = fresh_budget(budget)
    generator = rng if rng is not None else np.random.default_rng(0)
    prev = text
    s = text
    for _ in range(MAX_PASSES):
        budget.charge(SUBSTITUTION_WORK, 4 * len(s))  # each stage below scans the whole text
        s = expand_variables(s, variables, env_fallback=False, budget=budget)
        s = _expand_env(s, budget)
        s = _expand_commands(s, allow_shell, budget)
        s = _expand_math(s, variables, generator, budget)
        if s == prev:
            break
        prev = s
    return s
