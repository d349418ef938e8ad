"""Run one piece of untrusted (student) code in a child process, with a wall-time and a memory limit.

Why a child process and not a thread or ``try/except``: student code can loop forever, call
``sys.exit`` or ``os._exit``, allocate 50 GB, or crash the interpreter in a C extension. None of
these may take the grader down or hide the other items' results. So every item runs as
``python -m practica.grading._child REQUEST.json`` (the same interpreter as the grader, so the same
venv and the same ROS wheels), in its own session (the whole process group is killed on timeout),
with ``RLIMIT_AS`` (address space) and ``RLIMIT_CORE = 0`` set in the child before any student code
is imported. Arguments and the result cross the boundary as JSON files, never as pickles: nothing
the child returns is executed by the parent, and a result that is not JSON is itself a failure.

A *target* is ``"package.module:function"`` or ``"/path/to/file.py:function"``. Each failure
mode becomes a :class:`SandboxResult` with ``ok=False``, a ``kind`` and a one-line ``error`` a
student can act on:

============  ===================================================================================
kind          when
============  ===================================================================================
exception     the function raised (the message names the exception and the student's line)
timeout       it ran past the wall-time limit (infinite loop, deadlock, or just too slow)
memory        ``MemoryError``, or the child died while near the memory limit
exit          ``sys.exit(...)`` / ``SystemExit``, or the process ended (``os._exit``) with no result
crash         killed by a signal (segfault, abort) - a bug in a C extension or ``ctypes`` misuse
bad-result    the function returned something that is not JSON (a numpy array, an object...)
============  ===================================================================================
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

#: default limits; ``practica grade --timeout`` overrides the wall time per item
DEFAULT_TIMEOUT_S = 60.0
DEFAULT_MEMORY_MB = 2048
#: how much of the child's stdout / stderr is kept (the end is kept: tracebacks are at the end)
OUTPUT_LIMIT = 20_000


@dataclass
class SandboxResult:
    """What one sandboxed call produced. ``value`` is the function's (JSON) return value when ok."""

    ok: bool
    kind: str = "ok"
    value: Any = None
    error: str = ""
    traceback: str = ""
    stdout: str = ""
    stderr: str = ""
    wall_time: float = 0.0
    returncode: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def target_of(func: str | Callable[..., Any]) -> str:
    """``"module:function"`` for a module-level function (or pass the string through)."""
    if isinstance(func, str):
        return func
    module, qualname = getattr(func, "__module__", None), getattr(func, "__qualname__", "")
    if not module or "<" in qualname or "." in qualname:
        raise ValueError(f"{func!r} is not a module-level function; pass 'module:function' or 'file.py:function'")
    if module == "__main__":
        main_file = getattr(sys.modules["__main__"], "__file__", None)
        if not main_file:
            raise ValueError("a function defined in an interactive __main__ cannot be sent to a child process")
        module = str(Path(main_file).resolve())
    return f"{module}:{qualname}"


def _tail(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError:
        return ""
    text = data[-OUTPUT_LIMIT:].decode("utf-8", errors="replace")
    return ("[... output truncated ...]\n" + text) if len(data) > OUTPUT_LIMIT else text


def _child_env(extra: dict[str, str] | None) -> dict[str, str]:
    env = dict(os.environ)
    # One thread per BLAS / numba pool: 2 shared cores, and each thread reserves address space
    # that counts against RLIMIT_AS.
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env.setdefault(var, "1")
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("MPLBACKEND", "Agg")
    env.pop("PYTHONINSPECT", None)
    if extra:
        env.update(extra)
    return env


def _kill_group(proc: subprocess.Popen) -> None:
    """SIGKILL the child's whole session (it may have started threads or processes of its own)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:  # pragma: no cover - a zombie we cannot reap
        pass


def run_in_sandbox(func: str | Callable[..., Any], *args: Any, timeout: float = DEFAULT_TIMEOUT_S,
                   memory_mb: int | None = DEFAULT_MEMORY_MB, cwd: str | Path | None = None,
                   env: dict[str, str] | None = None, **kwargs: Any) -> SandboxResult:
    """Call ``func(*args, **kwargs)`` in a child process; never raises for anything the child does.

    ``args``/``kwargs`` must be JSON (paths as strings). ``timeout`` is wall seconds including the
    child's start-up (about a second to import numpy and practica); ``memory_mb`` caps the
    child's address space (None: no cap). Raises only for the caller's own mistakes (a target that
    is not a string or a module-level function, arguments that are not JSON).
    """
    target = target_of(func)
    with tempfile.TemporaryDirectory(prefix="practica-sandbox-") as tmp:
        tmpdir = Path(tmp)
        request = {"target": target, "args": list(args), "kwargs": kwargs,
                   "memory_mb": memory_mb, "result": str(tmpdir / "result.json")}
        req_path = tmpdir / "request.json"
        req_path.write_text(json.dumps(request), encoding="utf-8")
        out_path, err_path = tmpdir / "stdout.txt", tmpdir / "stderr.txt"
        t0 = time.monotonic()
        with open(out_path, "wb") as out, open(err_path, "wb") as err:
            proc = subprocess.Popen([sys.executable, "-m", "practica.grading._child", str(req_path)],
                                    stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                                    cwd=str(cwd) if cwd else None, env=_child_env(env),
                                    start_new_session=True)
            timed_out = False
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                timed_out = True
            finally:
                # also reaps anything the child left running in its session
                _kill_group(proc)
        wall = time.monotonic() - t0
        stdout, stderr = _tail(out_path), _tail(err_path)
        rc = proc.returncode
        base = {"stdout": stdout, "stderr": stderr, "wall_time": wall, "returncode": None if timed_out else rc}
        if timed_out:
            return SandboxResult(False, "timeout", error=(
                f"did not finish within {timeout:g} s of wall time (an infinite loop, a blocking wait that "
                "never ends, or far too slow); it was stopped"), **base)
        result_path = Path(request["result"])
        payload = None
        if result_path.is_file():
            try:
                payload = json.loads(result_path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                payload = None
        if payload is not None:
            return SandboxResult(ok=bool(payload.get("ok")), kind=payload.get("kind", "ok"),
                                 value=payload.get("value"), error=payload.get("error", ""),
                                 traceback=payload.get("traceback", ""), **base)
        if rc is not None and rc < 0:
            try:
                name = signal.Signals(-rc).name
            except ValueError:
                name = f"signal {-rc}"
            if -rc == signal.SIGKILL and memory_mb:
                return SandboxResult(False, "memory", error=(
                    f"the process was killed (SIGKILL), most likely for using too much memory "
                    f"(limit {memory_mb} MB)"), **base)
            hint = " (a segmentation fault: usually a C extension or ctypes misuse)" if name == "SIGSEGV" else ""
            return SandboxResult(False, "crash", error=f"the Python process crashed with {name}{hint}", **base)
        if "MemoryError" in stderr or "std::bad_alloc" in stderr:
            return SandboxResult(False, "memory", error=(
                f"ran out of memory (limit {memory_mb} MB) while starting or finishing"), **base)
        return SandboxResult(False, "exit", error=(
            f"the process ended with exit status {rc} before returning a result "
            "(os._exit() or a library that ends the interpreter?); never exit from code the grader calls"),
            **base)


__all__ = ["DEFAULT_MEMORY_MB", "DEFAULT_TIMEOUT_S", "SandboxResult", "run_in_sandbox", "target_of"]
