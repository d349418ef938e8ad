"""The student's module as the grader sees it: a proxy to a sandboxed child, never the module itself.

:class:`RemoteModule` looks enough like the student's module for the checks of
:mod:`practica.checks.assignment3` to run unchanged in the grader's process:

- ``remote.attractive_force(q, goal, k, d)`` sends the function's name and the grader's inputs
  to the child, which evaluates the student's function and answers plain data; the answer is
  validated here (kinds, sizes, depth) and rebuilt as numbers, tuples and numpy arrays. The
  check, in the grader, judges it. A call that does not answer within ``call_timeout`` wall
  seconds costs that check, and the next call gets a fresh child.
- ``remote.create_controller(node, ...)`` (the factory the assignment's
  :class:`~practica.course.registry.NodeSpec` names) starts the student's node in a fresh child
  on the channel backend and connects it to ``node``'s context (the grader's simulator) with a
  :class:`~.bridge.NodeBridge`. The child reports, with every step, exactly the public attributes the
  NodeSpec asks for (Assignment 3: ``last_forces``, ``goal``, ``reached``), and the returned
  :class:`~.bridge.RemoteController` exposes them validated as the kinds declared there (numbers, pairs,
  booleans), plus ``last_cmd``: what the node actually published.
- ``remote.start_main(node)`` does the same for a whole-node submission (the lab's style: a
  ``main()`` that calls ``practica.connect()`` / ``create_node`` and spins).

Wall time: each lockstep step has ``step_timeout``, each node run ``run_timeout`` and the whole
module ``total_timeout`` wall seconds of the grader waiting for the student's code (pure calls and
node steps; the grader's own simulation is not counted). A node that is slow on purpose, just
under the step budget at every step, is stopped once the module's total is used up: every later
call and node run fails at once with "too slow", so one submission cannot hold a grading worker
for long (a normal submission uses about 20 s of its 240 s default).

Nothing the child sends is executed or trusted beyond plain data.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from practica.backends.wire import (
    OP_CALL,
    OP_LOAD,
    ChannelError,
    Opaque,
    decode_value,
    encode_arg,
)
from practica.course.registry import NodeSpec

from ..portable import zygote_available
from .process import SUBMISSION_MOUNT, Child, Limits, error_text

if TYPE_CHECKING:
    from .bridge import RemoteController

#: wall seconds for the child to start (Python, numpy, practica, the student's module)
STARTUP_BUDGET_S = 30.0
#: wall seconds one pure-piece call may take
CALL_BUDGET_S = 10.0
#: wall seconds of the student's code per module (every pure call and node step of one submission)
TOTAL_BUDGET_S = 240.0
#: wall seconds the child may take to answer one lockstep step (simulated-time independent)
STEP_BUDGET_S = 2.0
#: simulated seconds between lockstep steps
STEP_S = 0.01
#: a child with timers is stepped at its next timer, or at least this often [ns of simulated time]
MAX_BATCH_NS = 100_000_000


class StudentCodeError(Exception):
    """The student's code raised (in the child); ``student_type`` is its exception's name."""

    def __init__(self, text: str, student_type: str = "Exception"):
        super().__init__(text)
        self.student_type = student_type


def _first_opaque(value: Any) -> Opaque | None:
    """The first :class:`Opaque` in a decoded value (it is at most ``MAX_VALUE_DEPTH`` deep), else None."""
    if isinstance(value, Opaque):
        return value
    items = value.values() if isinstance(value, dict) else value if isinstance(value, (list, tuple)) else ()
    for v in items:
        found = _first_opaque(v)
        if found is not None:
            return found
    return None


def _raise_student_error(err: Any) -> None:
    err = err if isinstance(err, dict) else {}
    nie = err.get("not_implemented")
    if isinstance(nie, str):
        raise NotImplementedError(nie[:300])
    typ = err.get("type") if isinstance(err.get("type"), str) else "Exception"
    raise StudentCodeError(error_text(err), typ[:100])


def _import_error(text: str, isolation: str) -> ImportError:
    exc = ImportError(text)
    exc.isolation = isolation  # type: ignore[attr-defined]  # how the failed import was isolated
    return exc


# ----------------------------------------------------------------------------------- the module
class RemoteModule:
    """A student's ``.py`` file, loaded only in sandboxed children (see the module docstring)."""

    def __init__(self, path: str | Path, *, limits: Limits | None = None, isolation: str = "auto",
                 call_timeout: float = CALL_BUDGET_S, step_timeout: float = STEP_BUDGET_S,
                 run_timeout: float = 60.0, total_timeout: float = TOTAL_BUDGET_S, files: Path | None = None,
                 node: NodeSpec | None = None):
        #: how the node is built and what state the grader reads from it (the assignment's declaration)
        self.node = node or NodeSpec()
        self.host_path = Path(path).resolve()
        self.files = Path(files).resolve() if files else self.host_path.parent
        rel = self.host_path.relative_to(self.files)
        self.inside_path = f"{SUBMISSION_MOUNT}/{rel.as_posix()}"
        self.limits = limits or Limits()
        self.isolation_mode = isolation
        self.call_timeout, self.step_timeout, self.run_timeout = call_timeout, step_timeout, run_timeout
        self.total_timeout = float(total_timeout)
        #: wall seconds the student's code has used so far (finished calls and node runs)
        self.wall_used = 0.0
        self._child: Child | None = None
        self._zygote: Child | None = None
        self.callables: set[str] = set()
        self.params: dict[str, Any] = {}
        self.isolation = "none"
        #: node runs side by side (:class:`practica.grading.runs.Pool`); None: :func:`~practica.grading.runs.default_jobs`
        self.jobs: int | None = None
        self.__file__ = str(self.host_path)
        self.__name__ = self.host_path.stem
        self._load()

    # --- the pure-piece child -------------------------------------------------------------------
    def _fresh_child(self) -> Child:
        """A fresh process for the student's code: forked from this module's zygote (one sandbox
        per submission, warm imports), which is (re)started when needed. Where there is no fork
        (Windows) each is a new child process."""
        if not zygote_available():
            child = Child({SUBMISSION_MOUNT: self.files}, limits=self.limits, isolation=self.isolation_mode)
            self.isolation = child.isolation
            return child
        for _ in range(2):
            if self._zygote is None or self._zygote.proc.poll() is not None:
                if self._zygote is not None:
                    self._zygote.close()
                self._zygote = Child({SUBMISSION_MOUNT: self.files}, limits=self.limits,
                                     isolation=self.isolation_mode, zygote=True)
                self.isolation = self._zygote.isolation
            try:
                return self._zygote.fork()
            except ChannelError:
                self._zygote.close()
                self._zygote = None
        raise _import_error("the sandbox could not start a process for your code", self.isolation)

    def spawn(self) -> tuple[Child, dict[str, Any]]:
        """A fresh child with the student's module loaded: (child, its load answer)."""
        child = self._fresh_child()
        budget = max(0.5, min(STARTUP_BUDGET_S, self.total_timeout - self.wall_used))
        t0 = time.monotonic()
        try:
            reply = child.request({"op": OP_LOAD, "path": child.path(self.inside_path)}, budget)
        except ChannelError:
            time.sleep(0.05)
            why = child.exit_reason() or f"importing it did not finish within {budget:g} s " \
                                          "(an endless loop or a blocking call at import time?)"
            child.close()
            raise _import_error(why, child.isolation) from None
        finally:  # importing the module again in each fresh child counts toward the submission's budget
            self.wall_used += time.monotonic() - t0
        if not isinstance(reply, dict) or not reply.get("ok"):
            child.close()
            err = reply.get("error") if isinstance(reply, dict) else None
            raise _import_error(error_text(err if isinstance(err, dict) else {}), child.isolation)
        return child, reply

    def _load(self) -> None:
        child, reply = self.spawn()
        self._child = child
        names = reply.get("callables")
        self.callables = {n for n in names if isinstance(n, str)} if isinstance(names, list) else set()
        try:
            params = decode_value(reply.get("params"))
        except ChannelError:
            params = None
        self.params = {k: v for k, v in params.items() if isinstance(v, (int, float, str, tuple, list, type(None)))} \
            if isinstance(params, dict) else {}

    def too_slow_message(self) -> str:
        return (f"your node was too slow: your code used the whole wall-time budget of this submission "
                f"({self.total_timeout:g} s; a normal submission needs about 20 s), so this item and the ones after "
                "it were stopped or not run. Look for time.sleep, busy waits or heavy work in your callbacks and "
                "pieces")

    def too_slow(self) -> str | None:
        """The "too slow" message once the module's total wall budget is used up, else None."""
        return self.too_slow_message() if self.wall_used >= self.total_timeout else None

    def call(self, name: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
        """``name(*args, **kwargs)`` evaluated by the child; the answer as validated data."""
        slow = self.too_slow()
        if slow:
            raise StudentCodeError(slow, "Timeout")
        if self._child is None:
            self._child, _ = self.spawn()
        child = self._child
        budget = min(self.call_timeout, max(0.1, self.total_timeout - self.wall_used))
        t0 = time.monotonic()
        try:
            reply = child.request({"op": OP_CALL, "name": name, "args": [encode_arg(a) for a in args],
                                   "kwargs": {k: encode_arg(v) for k, v in kwargs.items()}}, budget)
        except ChannelError:
            time.sleep(0.05)
            why = child.exit_reason() or (f"{name}() did not return within {budget:g} s (an endless "
                                          "loop or a blocking call?); it was stopped")
            child.close()
            self._child = None
            raise StudentCodeError(why, "Timeout" if "did not return" in why else "Exit") from None
        finally:
            self.wall_used += time.monotonic() - t0
        if not isinstance(reply, dict):
            raise StudentCodeError(f"{name}() answered something that is not a result", "BadResult")
        if not reply.get("ok"):
            _raise_student_error(reply.get("error"))
        try:
            value = decode_value(reply.get("value"))
        except ChannelError as exc:
            raise StudentCodeError(f"{name}() returned {exc}", "BadResult") from None
        opaque = _first_opaque(value)
        if opaque is not None:  # the checks would fail on it in their own code and blame the grader
            raise StudentCodeError(f"{name}() returned {opaque!r}, an object, not numbers (a list, tuple or "
                                   "numpy array of floats)", "BadResult")
        return value

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name not in self.__dict__.get("callables", ()):
            if name == "PARAMS" and "params" in self.__dict__:
                return dict(self.params)
            raise AttributeError(name)
        if name == self.__dict__["node"].factory:
            return self._create_controller
        if name == "main":
            return self.start_main

        def proxy(*args: Any, **kwargs: Any) -> Any:
            return self.call(name, args, kwargs)

        proxy.__name__ = name
        return proxy

    # --- nodes ---------------------------------------------------------------------------------
    def _create_controller(self, node: Any, **kwargs: Any) -> RemoteController:
        """``create_controller`` as the checks call it (present only if the student's file has one)."""
        from .bridge import (  # a cycle: the bridge uses this module's codec
            NodeBridge,
            RemoteController,
        )

        return RemoteController(NodeBridge(self, node, "controller", kwargs))

    def start_main(self, node: Any) -> RemoteController:
        """Run the student's ``main()`` as the node (whole-node submissions)."""
        from .bridge import (  # a cycle: the bridge uses this module's codec
            NodeBridge,
            RemoteController,
        )

        return RemoteController(NodeBridge(self, node, "main", {}))

    @property
    def has_main(self) -> bool:
        return "main" in self.callables

    def close(self) -> None:
        if self._child is not None:
            self._child.close()
            self._child = None
        if self._zygote is not None:
            self._zygote.close()
            self._zygote = None

    def __enter__(self) -> RemoteModule:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


__all__ = ["Opaque", "RemoteModule", "StudentCodeError", "decode_value", "encode_arg"]
