"""The child side of :mod:`practica.grading.sandbox`: ``python -m practica.grading._child REQUEST.json``.

Limits are set first, then the target is imported and called; the outcome is written as JSON to
the path the request names, and the process ends with ``os._exit`` so that threads the student
left running (a spinner, a timer) cannot keep it alive. Kept free of practica imports so that a
broken practica install still reports its error through the same channel.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import os
import sys
import traceback
from pathlib import Path
from typing import Any


def _set_limits(memory_mb: int | None) -> None:
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    if memory_mb:
        limit = int(memory_mb) * 1024 * 1024
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        if hard != resource.RLIM_INFINITY:
            limit = min(limit, hard)
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def load_target(target: str) -> Any:
    """``"pkg.mod:func"`` or ``"/path/file.py:func"`` -> the function object."""
    module_name, _, func_name = target.rpartition(":")
    if not module_name or not func_name:
        raise ValueError(f"target {target!r} is not 'module:function' or 'file.py:function'")
    if module_name.endswith(".py"):
        path = Path(module_name).resolve()
        sys.path.insert(0, str(path.parent))  # the student's module may import its siblings
        spec = importlib.util.spec_from_file_location(f"_sandboxed_{path.stem}", path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import {path}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    else:
        module = importlib.import_module(module_name)
    obj: Any = module
    for part in func_name.split("."):
        obj = getattr(obj, part)
    return obj


def where(exc: BaseException) -> str:
    """``file.py:LINE in func`` for the innermost frame outside the standard library and practica.

    That is the student's line when they wrote the bug, rather than the library frame it blew
    up in; it falls back to the innermost frame.
    """
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    stdlib = os.path.dirname(os.__file__)
    pkg = str(Path(__file__).resolve().parent.parent)
    chosen = frames[-1]
    for fr in reversed(frames):
        f = os.path.abspath(fr.filename)
        if not (f.startswith(stdlib) or f.startswith(pkg) or "site-packages" in f or f.startswith("<")):
            chosen = fr
            break
    return f"{Path(chosen.filename).name}:{chosen.lineno} in {chosen.name}"


def main(argv: list[str]) -> None:
    request = json.loads(Path(argv[1]).read_text(encoding="utf-8"))
    result_path = Path(request["result"])
    outcome: dict[str, Any]
    try:
        _set_limits(request.get("memory_mb"))
        func = load_target(request["target"])
        value = func(*request.get("args", []), **request.get("kwargs", {}))
        try:
            text = json.dumps({"ok": True, "kind": "ok", "value": value})
        except (TypeError, ValueError) as exc:
            outcome = {"ok": False, "kind": "bad-result",
                       "error": f"returned a value that is not JSON ({type(value).__name__}): {exc}"}
        else:
            result_path.write_text(text, encoding="utf-8")
            outcome = {}
    except SystemExit as exc:
        outcome = {"ok": False, "kind": "exit", "error": (
            f"called sys.exit({exc.code!r}) at {where(exc)}; code the grader calls must return, not exit")}
    except MemoryError as exc:
        outcome = {"ok": False, "kind": "memory", "traceback": traceback.format_exc(), "error": (
            f"MemoryError at {where(exc)}: it tried to allocate more than the memory limit "
            f"({request.get('memory_mb')} MB)")}
    except BaseException as exc:  # noqa: BLE001 - everything the student can raise is a result
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        outcome = {"ok": False, "kind": "exception", "traceback": traceback.format_exc(),
                   "error": f"{type(exc).__name__}{': ' + msg if msg else ''} (at {where(exc)})"}
    if outcome:
        try:
            result_path.write_text(json.dumps(outcome), encoding="utf-8")
        except MemoryError:  # pragma: no cover - nothing left to report with
            pass
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    main(sys.argv)
