"""Say which earlier cell to run when a notebook cell uses a name nobody has defined yet.

Running a cell before the setup cell (or after a kernel restart) gives ``NameError: name 'SIM'
is not defined``, which does not say that an earlier cell defines it. Once practica is imported
in a kernel, :func:`install` adds one line under every ``NameError`` traceback (IPython's custom
exception hook; the traceback itself is unchanged and nothing wraps the student's code):

- when the kernel knows the notebook's file (JupyterLab and VS Code tell it), the line names the
  first code cell that defines that name, by its first line, e.g. *"SIM is set by the cell that
  starts with `import os` (the setup cell): run it first"*;
- otherwise it says to run the setup cell above first.

A name that no cell of the notebook defines is most likely a typo, and the line says so.
"""

from __future__ import annotations

import ast
import json
import os
from pathlib import Path
from typing import Any

_installed: set[int] = set()


def _names_defined(source: str) -> set[str]:
    """Names a cell binds at its top level (assignments, imports, defs, for/with targets)."""
    lines = [ln for ln in source.splitlines() if not ln.lstrip().startswith(("%", "!"))]
    try:
        tree = ast.parse("\n".join(lines))
    except SyntaxError:
        return set()
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            out.add(node.id)
        elif isinstance(node, ast.alias):
            out.add((node.asname or node.name).split(".")[0])
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.Global):
            out.update(node.names)
    return out


def notebook_path(namespace: dict[str, Any] | None = None) -> Path | None:
    """The notebook this kernel runs, when the front end said so (else None)."""
    ns = namespace or {}
    for candidate in (ns.get("__vsc_ipynb_file__"), ns.get("__session__"), os.environ.get("JPY_SESSION_NAME")):
        if candidate and str(candidate).endswith(".ipynb"):
            p = Path(str(candidate))
            if not p.is_absolute():
                p = Path.cwd() / p.name if (Path.cwd() / p.name).exists() else Path.cwd() / p
            if p.exists():
                return p
    return None


def defining_cell(notebook: Path, name: str) -> tuple[int, str] | None:
    """(position among the code cells, first line) of the first code cell defining ``name``."""
    try:
        nb = json.loads(notebook.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    k = 0
    for cell in nb.get("cells", []):
        if cell.get("cell_type") != "code":
            continue
        k += 1
        source = "".join(cell.get("source", []))
        if name in _names_defined(source):
            first = next((ln.strip() for ln in source.splitlines() if ln.strip() and not ln.strip().startswith("#")),
                         "")
            return k, first
    return None


def hint_for(name: str, namespace: dict[str, Any] | None = None) -> str:
    """The line shown under ``NameError: name '<name>' is not defined``."""
    nb = notebook_path(namespace)
    if nb is not None:
        found = defining_cell(nb, name)
        if found is None:
            return (f"practica: no cell of {nb.name} defines {name!r}: check its spelling, "
                    "or run the setup cell above first")
        k, first = found
        which = " (the setup cell)" if k == 1 else ""
        return (f"practica: {name!r} is set by an earlier cell that has not run in this kernel: the code "
                f"cell that starts with `{first[:60]}`{which}. Run it first (or Run > Run All Above "
                "Selected Cell), starting with the setup cell above.")
    return (f"practica: {name!r} comes from an earlier cell that has not run in this kernel: run the setup "
            "cell above first (or Run > Run All Above Selected Cell).")


def _on_name_error(shell: Any, etype: type, value: BaseException, tb: Any, tb_offset: int | None = None):
    shell.showtraceback((etype, value, tb), tb_offset=tb_offset)
    name = getattr(value, "name", None)
    if name:
        print(hint_for(name, getattr(shell, "user_ns", None)))
    return None


def install() -> None:
    """Add the hint under NameErrors in this IPython kernel (once; nothing outside a kernel)."""
    try:
        from IPython import get_ipython
    except ImportError:
        return
    shell = get_ipython()
    if shell is None or getattr(shell, "kernel", None) is None or id(shell) in _installed:
        return
    if getattr(shell, "CustomTB", None) is not None and getattr(shell, "custom_exceptions", ()):
        return  # someone else's custom handler: leave it alone
    _installed.add(id(shell))
    shell.set_custom_exc((NameError,), _on_name_error)


__all__ = ["defining_cell", "hint_for", "install", "notebook_path"]
