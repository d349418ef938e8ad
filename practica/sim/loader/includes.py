"""``<include>``, ``<if>`` and class-definition resolution (``xml_utils.cpp`` in MVSim).

An included file is read as text, its ``${var}`` / ``${var|default}`` replaced with the including
scope's variables plus the include's attributes (plus ``MVSIM_CURRENT_FILE_DIRECTORY``), and then
parsed; it may hold several top-level elements. Paths are relative to the including file.
Cycles, runaway nesting and too many includes are errors; every element read from an included
file remembers the include chain that brought it in, so errors inside it name who included it.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections import ChainMap
from collections.abc import Collection, Iterator
from pathlib import Path

from .context import LoadContext
from .limits import INCLUDES, MAX_INCLUDE_DEPTH, MAX_NESTING, LimitExceeded
from .substitution import SubstitutionError, expand_variables
from .xml_tree import Node, parse_xml_text, read_text

RETAIN_FOR_VEHICLES = frozenset({"NAME", "PARENT_NAME"})

_TRUE_WORDS = {"y", "Y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "ON", "On"}
_STRTOLL = re.compile(r"\s*[+-]?(?:0[xX]([0-9a-fA-F]+)|(0[0-7]*|[1-9][0-9]*))")


def condition_is_true(text: str) -> bool:
    """MVSim's ``<if condition>`` truth: yes/true/on words, or a non-zero leading integer.

    Decided on the digits themselves (any non-zero digit), so a condition of a million digits
    costs no big-integer conversion (strtoll reads "08" as octal 0: false, as here).
    """
    if text in _TRUE_WORDS:
        return True
    m = _STRTOLL.match(text)
    if not m:
        return False
    digits = m.group(1) if m.group(1) is not None else m.group(2)
    return digits.strip("0") != ""


def evaluate_if(node: Node, ctx: LoadContext) -> bool:
    if "condition" not in node.attrib:
        raise node.error("XML tag <if> must have a 'condition=\"xxx\"' attribute")
    return condition_is_true(ctx.parse(node, node.attrib["condition"], what="condition"))


def include_path(node: Node, ctx: LoadContext) -> Path:
    if "file" not in node.attrib:
        raise node.error("XML tag <include> must have a 'file=\"xxx\"' attribute")
    path = ctx.resolve_path(node, node.attrib["file"])
    if not path.is_file():
        raise node.error(f"included file '{path}' not found")
    return path


@contextlib.contextmanager
def including(node: Node, ctx: LoadContext, path: Path) -> Iterator[None]:
    """Mark ``path`` as being included while its content is processed (cycle detection)."""
    key = Path(os.path.realpath(path))
    if key in ctx.include_stack:
        chain = " -> ".join(p.name for p in [*ctx.include_stack, key])
        raise node.error(f"include cycle: {chain}")
    if len(ctx.include_stack) >= MAX_INCLUDE_DEPTH:
        raise node.error(f"includes nested deeper than the limit of {MAX_INCLUDE_DEPTH} levels")
    ctx.charge(node, INCLUDES)
    ctx.include_stack.append(key)
    try:
        yield
    finally:
        ctx.include_stack.pop()


def read_include(node: Node, ctx: LoadContext, path: Path, retain: Collection[str] = ()) -> Node:
    """Substitute and parse the file of ``<include>`` ``node``; a synthetic root holds its elements.

    The elements remember that ``node`` included them (after whatever included ``node``'s file).
    """
    own = {k: v for k, v in node.attrib.items() if k != "file"}
    own["MVSIM_CURRENT_FILE_DIRECTORY"] = str(path.parent.absolute())
    variables = ChainMap(own, ctx.variables)  # no copy of all world variables per include
    chain = (node.site(), *node.included_from)
    text = read_text(path, chain)
    try:
        text = expand_variables(
            text, variables, retain=retain, env_fallback=True, budget=ctx.budget
        )
    except (SubstitutionError, LimitExceeded) as exc:
        raise node.error(f"while including '{path}': {exc}") from None
    return parse_xml_text(text, path, multiple_roots=True, included_from=chain, budget=ctx.budget)


def resolve_class(node: Node, ctx: LoadContext, retain: Collection[str] = ()) -> Node:
    """A copy of a ``vehicle:class`` / ``block:class`` with its includes and ifs solved now.

    MVSim re-serialises the class with includes expanded at definition time; values inside are
    still substituted later, when an instance is built.
    """
    out = Node(
        node.tag, dict(node.attrib), node.file, node.line, node.text, [], node.included_from
    )
    for child in node.children:
        out.children.extend(_solve(child, ctx, retain, 1))
    return out


def nesting_error() -> str:
    return f"elements nested deeper than the limit of {MAX_NESTING} levels, counting includers"


def _solve(node: Node, ctx: LoadContext, retain: Collection[str], depth: int) -> list[Node]:
    if depth >= MAX_NESTING:
        raise node.error(nesting_error())
    if node.tag == "include":
        path = include_path(node, ctx)
        with including(node, ctx, path):
            root = read_include(node, ctx, path, retain)
            solved: list[Node] = []
            for c in root.children:
                solved.extend(_solve(c, ctx, retain, depth + 1))
        return solved
    if node.tag == "if":
        if not evaluate_if(node, ctx):
            return []
        solved = []
        for c in node.children:
            solved.extend(_solve(c, ctx, retain, depth + 1))
        return solved
    return [node.copy()]
