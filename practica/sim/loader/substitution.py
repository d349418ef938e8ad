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
"""

from __future__ import annotations

import os
import shlex
import subprocess
from collections.abc import Collection, Mapping

import numpy as np

from .expressions import ExpressionError, evaluate, format_g, numeric_prefix

MAX_PASSES = 10
MAX_REPLACEMENTS = 10_000
MAX_TEXT_LENGTH = 5_000_000
SHELL_TIMEOUT_S = 10.0


class SubstitutionError(ValueError):
    """A substitution that cannot be done (unknown variable, unbalanced braces, refused shell...)."""


def _find_closing(text: str, pos: int, close: str = "}", open_: str = "{") -> int:
    """Index of the brace closing the one just before ``pos``, honouring nesting; -1 if none."""
    depth = 1
    for i in range(pos, len(text)):
        ch = text[i]
        if ch == open_:
            depth += 1
        elif ch == close:
            depth -= 1
            if depth == 0:
                return i
    return -1


def _check_growth(text: str, count: int) -> None:
    if count > MAX_REPLACEMENTS:
        raise SubstitutionError("too many substitutions (a variable that refers to itself?)")
    if len(text) > MAX_TEXT_LENGTH:
        raise SubstitutionError("text grew too large during substitution")


def expand_variables(
    text: str,
    variables: Mapping[str, str],
    *,
    retain: Collection[str] = (),
    env_fallback: bool = True,
) -> str:
    """Replace every ``${name}`` / ``${name|default}`` in ``text``.

    Lookup order: ``variables``, then (with ``env_fallback``) the process environment, then the
    default. A name in ``retain`` is left untouched. Replacement text is scanned again, so
    defaults and values may themselves contain ``${...}``. An unknown name without default
    raises :class:`SubstitutionError` naming it, as MVSim does.
    """
    count = 0
    search_from = 0
    while True:
        start = text.find("${", search_from)
        if start < 0:
            return text
        end = _find_closing(text, start + 2)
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
        search_from = 0
        count += 1
        _check_growth(text, count)


def _expand_env(text: str) -> str:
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
        _check_growth(text, count)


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


def _expand_commands(text: str, allow_shell: bool) -> str:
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
        _check_growth(text, count)


def numeric_variables(variables: Mapping[str, str]) -> dict[str, float]:
    """The variables an expression can see: those whose value starts with a number."""
    out: dict[str, float] = {}
    for k, v in variables.items():
        num = numeric_prefix(v)
        if num is not None:
            out[k] = num
    return out


def _expand_math(text: str, variables: Mapping[str, str], rng: np.random.Generator) -> str:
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
            numeric = numeric_variables(variables)
        try:
            value = evaluate(text[start + 3 : end], numeric, rng)
        except ExpressionError as exc:
            raise SubstitutionError(str(exc)) from exc
        text = text[:start] + format_g(value) + text[end + 1 :]
        count += 1
        _check_growth(text, count)


def parse_value(
    text: str,
    variables: Mapping[str, str],
    *,
    rng: np.random.Generator | None = None,
    allow_shell: bool = False,
) -> str:
    """Fully substitute one value the way ``mvsim::parse`` does (up to 10 passes).

    Superset of MVSim: ``${var|default}`` is also understood here (MVSim only understands it in
    included files' text, where it has been replaced already anyway).
    """
    if "$" not in text:
        return text
    generator = rng if rng is not None else np.random.default_rng(0)
    prev = text
    s = text
    for _ in range(MAX_PASSES):
        s = expand_variables(s, variables, env_fallback=False)
        s = _expand_env(s)
        s = _expand_commands(s, allow_shell)
        s = _expand_math(s, variables, generator)
        if s == prev:
            break
        prev = s
    return s
