"""ROS 2's code style for the exported package: what ``colcon test`` checks with ament's linters.

``ros2 pkg create`` packages run ament_flake8 (99 columns, single quotes for inline strings,
google import order, flake8-builtins/-comprehensions/-docstrings/-import-order/-quotes) and
ament_pep257 (PEP 257 with ament's choices: a multi-line docstring's summary starts on its
second line). practica's own code follows its ruff style (double quotes, summary on the first
line), so a student's module that is clean here would fail there on style alone.

``restyle`` converts what can be converted without any doubt, and proves it: double-quoted
inline strings become single-quoted when that spells the same value, multi-line docstrings
start on their second line, and adjacent one-line standard-library imports are put in google
order. The result must parse to the same AST as the original (docstrings compared after
``inspect.cleandoc``; reordered imports as the same statements), else the source is returned as
it was. What cannot be converted safely (long lines, other import orders, missing docstrings)
is left to the author: ``lint`` runs the real linters, when installed, and says where.
"""

from __future__ import annotations

import ast
import inspect
import io
import re
import subprocess
import sys
import tokenize
from pathlib import Path

__all__ = ["lint", "linters_available", "restyle"]

_PREFIX = re.compile(r"^([rRbBuUfF]*)(.*)$", re.S)


def _string_spans(source: str) -> list[tuple[tuple[int, int], tuple[int, int], str]]:
    """(start, end, text) of every string literal token (f-strings whole, on every Python)."""
    spans = []
    tokens = list(tokenize.generate_tokens(io.StringIO(source).readline))
    fstring_start = getattr(tokenize, "FSTRING_START", None)
    fstring_end = getattr(tokenize, "FSTRING_END", None)
    lines = source.splitlines(keepends=True)
    depth, start = 0, None
    for tok in tokens:
        if fstring_start is not None and tok.type == fstring_start:
            if depth == 0:
                start = tok.start
            depth += 1
        elif fstring_end is not None and tok.type == fstring_end:
            depth -= 1
            if depth == 0 and start is not None:
                spans.append((start, tok.end, _text(lines, start, tok.end)))
        elif tok.type == tokenize.STRING and depth == 0:
            spans.append((tok.start, tok.end, tok.string))
    return spans


def _text(lines: list[str], start: tuple[int, int], end: tuple[int, int]) -> str:
    (r0, c0), (r1, c1) = start, end
    if r0 == r1:
        return lines[r0 - 1][c0:c1]
    return lines[r0 - 1][c0:] + "".join(lines[r0:r1 - 1]) + lines[r1 - 1][:c1]


def _docstring_positions(tree: ast.AST) -> set[tuple[int, int]]:
    """(line, col) of every docstring: the first statement of a module, class or function."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                out.add((body[0].value.lineno, body[0].value.col_offset))
    return out


def _single_quoted(text: str) -> str | None:
    m = _PREFIX.match(text)
    prefix, rest = m.group(1), m.group(2)
    if rest.startswith('"""') or not rest.startswith('"') or not rest.endswith('"'):
        return None
    body = rest[1:-1]
    if "'" in body or '\\"' in body or "\n" in body:
        return None
    return f"{prefix}'{body}'"


def _second_line_summary(text: str, col: int) -> str | None:
    m = _PREFIX.match(text)
    prefix, rest = m.group(1), m.group(2)
    for q in ('"""', "'''"):
        if rest.startswith(q) and rest.endswith(q) and len(rest) >= 6:
            body = rest[3:-3]
            if "\n" in body and body[:1] not in ("\n", "\\") and body.strip():
                return f"{prefix}{q}\n{' ' * col}{body}{q}"
    return None


def _normalised(tree: ast.AST) -> str:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                body[0].value.value = inspect.cleandoc(body[0].value.value)
    return ast.dump(tree, include_attributes=False)


def _import_key(node: ast.stmt) -> str:
    name = node.module if isinstance(node, ast.ImportFrom) else node.names[0].name
    return (name or "").lower()


def _stdlib_import(node: ast.stmt) -> bool:
    if isinstance(node, ast.ImportFrom):
        if node.level or not node.module or node.module == "__future__":
            return False
        names = [node.module]
    elif isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        return False
    return node.lineno == node.end_lineno and all(
        n.split(".")[0] in sys.stdlib_module_names for n in names)


def _sorted_stdlib_imports(source: str) -> str:
    """Runs of adjacent one-line standard-library imports in google order (by module name,
    ``import x`` and ``from x import y`` alike). Their order cannot matter: nothing runs between
    them, and the standard library does not depend on what user code imported first."""
    lines = source.splitlines(keepends=True)
    body = ast.parse(source).body
    run: list[ast.stmt] = []
    runs = []
    for node in [*body, None]:
        if node is not None and _stdlib_import(node) and (not run or node.lineno == run[-1].lineno + 1):
            run.append(node)
            continue
        if len(run) > 1:
            runs.append(run)
        run = [node] if node is not None and _stdlib_import(node) else []
    for group in runs:
        ordered = sorted(group, key=_import_key)
        texts = [lines[n.lineno - 1] for n in ordered]
        for n, text in zip(group, texts, strict=True):
            lines[n.lineno - 1] = text
    return "".join(lines)


def restyle(source: str) -> str:
    """``source`` with ROS 2's quote, docstring and import-order conventions, provably the same
    program (or ``source`` itself)."""
    try:
        tree = ast.parse(source)
        spans = _string_spans(source)
    except (SyntaxError, tokenize.TokenError):
        return source
    docstrings = _docstring_positions(tree)
    lines = source.splitlines(keepends=True)
    edits = []
    for start, end, text in spans:
        new = (_second_line_summary(text, start[1]) if start in docstrings else _single_quoted(text))
        if new is not None and new != text:
            edits.append((start, end, new))
    for (r0, c0), (r1, c1), new in sorted(edits, reverse=True):
        head, tail = lines[r0 - 1][:c0], lines[r1 - 1][c1:]
        lines[r0 - 1:r1] = [head + new + tail]
        lines = "".join(lines).splitlines(keepends=True)
    result = "".join(lines)
    try:
        same = _normalised(ast.parse(result)) == _normalised(ast.parse(source))
        if same:
            reordered = _sorted_stdlib_imports(result)
            same_statements = sorted(ast.dump(n) for n in ast.parse(reordered).body) == sorted(
                ast.dump(n) for n in ast.parse(result).body)
            result = reordered if same_statements else result
    except SyntaxError:
        same = False
    return result if same else source


def linters_available() -> bool:
    try:
        import ament_flake8.main  # noqa: F401
        import ament_pep257.main  # noqa: F401
    except ImportError:
        return False
    return True


def lint(package_dir: str | Path) -> dict[str, tuple[int, str]]:
    """Run ament_flake8 and ament_pep257 on the package as ``colcon test`` does (its generated
    tests' arguments); ``{linter: (exit status, report)}``. Empty when they are not installed
    (``pip install -e '.[ament-lint]'``)."""
    if not linters_available():
        return {}
    out = {}
    for linter, args in (("ament_flake8", []), ("ament_pep257", [".", "test"])):
        done = subprocess.run([sys.executable, "-c", f"import sys; from {linter}.main import main; "
                               "sys.exit(main(argv=sys.argv[1:]))", *args],
                              cwd=package_dir, capture_output=True, text=True, timeout=300)
        out[linter] = (done.returncode, (done.stdout + done.stderr).strip())
    return out
