"""Independent node runs of one submission, side by side on the cores that are free.

A submission's scenarios and drives are independent runs: each its own simulator in the grader,
its own seed, its own fresh sandboxed child forked from the submission's zygote, its result plain
data. Run one after the other, a grade keeps one core busy at most (the grader's simulator and
the child take turns: lockstep). A :class:`Pool` runs them in worker processes forked from the
grader (warm: numpy, the simulator's compiled kernels, the course registry, the submission's
:class:`~.sandbox.remote.RemoteModule`), each with a control channel of its own to the same zygote
(:data:`~practica.backends.wire.ZYGOTE_CHANNEL`), while the grading process goes on with its own
checks. So the trust model does not move: the simulators and every verdict stay in grader
processes, the student's code in the one sandbox. What a run computes does not depend on where it
runs (same inputs, same seeds), so the results are the ones of a serial grade; only the wall time
differs.

How many: ``jobs`` (:func:`default_jobs`: the cores this process may use, 1 in a batch's worker,
which already has a core of its own, or what ``PRACTICA_GRADE_JOBS`` says). Serially instead (the
same runs, in the order submitted, in this process) where a worker cannot be forked: no ``fork``
or no zygote (Windows, macOS), a thread other than the main one (a Dask worker's task).

Wall budgets: each run is charged to the submission's budget (``wall_used``) as in a serial
grade; a worker starts each run with the submission's wall time used so far (the runs finished
by then included), so a submission slow on purpose is still stopped once its budget is gone.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import selectors
import signal
import socket
import threading
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from practica.backends.wire import ZYGOTE_CHANNEL, ChannelError, recv_frame, send_frame

from .portable import zygote_available
from .sandbox.process import Child

#: the environment variable that sets how many runs a grade puts side by side (1: one at a time)
JOBS_ENV = "PRACTICA_GRADE_JOBS"


def default_jobs() -> int:
    """How many node runs of one grade go side by side: ``PRACTICA_GRADE_JOBS`` when set, else 1
    in a worker process of a batch (its siblings have the other cores), else the cores this
    process may use."""
    env = os.environ.get(JOBS_ENV, "").strip()
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            pass
    if multiprocessing.parent_process() is not None:
        return 1
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def can_fork_workers(module: Any) -> bool:
    """Whether tasks on ``module`` (a :class:`~.sandbox.remote.RemoteModule`) can run in forked workers here."""
    return (zygote_available() and hasattr(os, "fork") and threading.current_thread() is threading.main_thread()
            and getattr(module, "_zygote", None) is not None and module._zygote.proc.poll() is None)


class _Running:
    """Stands for the zygote's process in a worker: it is the grader's child, not the worker's."""

    returncode = None
    pid = -1

    def poll(self) -> None:
        return None


class _ZygoteLink(Child):
    """The submission's zygote as a worker reaches it: the same sandbox, a control channel of its own."""

    def __init__(self, zygote: Child, sock: socket.socket):  # noqa: D107 - no Child.__init__
        self.zygote_of, self.sock = zygote, sock
        self.limits, self.mounts, self.isolation = zygote.limits, zygote.mounts, zygote.isolation
        self.nproc_limited, self.limited = zygote.nproc_limited, zygote.limited
        self.zygote = True
        self._rendezvous = None
        self.proc = _Running()

    @property
    def output(self) -> str:
        return self.zygote_of.output

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass


def _send(sock: socket.socket, obj: Any) -> None:
    """One message between the grading process and a worker: the wire's JSON frame (both ends are the grader)."""
    send_frame(sock, obj)


def _recv(sock: socket.socket) -> Any:
    """The next message from the other end (:class:`ChannelError` once it is gone)."""
    return recv_frame(sock, None)


def _worker(module: Any, tasks: Mapping[Any, Callable[[], Any]], link: socket.socket, ctrl: socket.socket) -> None:
    """A worker's life (in the forked process): take task keys, run them, send back their results
    and the wall seconds of student code they used; never returns."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the grader's process handles Ctrl-C and stops us
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        module._zygote = _ZygoteLink(module._zygote, ctrl)
        module._child = None  # the grader's pure-call child is its own: a worker starts its own when it needs one
        keys = {_wire_key(k): k for k in tasks}
        while True:
            msg = _recv(link)
            if msg is None:
                break
            key, used = msg
            module.wall_used = float(used)
            try:
                result = {"value": tasks[keys[_wire_key(key)]]()}
            except BaseException as exc:  # noqa: BLE001 - the grader's side of a task failed: say so
                result = {"raised": [type(exc).__name__, str(exc)[:500]]}
            result["wall"] = module.wall_used - float(used)
            _send(link, result)
    except BaseException:  # noqa: BLE001 - the grader's process sees the worker gone and runs its task itself
        code = 1
    finally:
        os._exit(code)


def _wire_key(key: Any) -> str:
    return json.dumps(key)


class TaskRaised(RuntimeError):
    """A task raised in a worker: its exception's type name (``kind``) and message."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


class Pool:
    """Runs side by side for one grade: tasks named by key (all of them known when the pool is
    made: its workers are forked with them), submitted in any order, taken when needed.

    ``submit(keys)`` queues runs (workers start them as soon as one is free, or, with no workers,
    :meth:`take` runs them here, in the order submitted); ``submit(keys, speculative=True)``
    queues runs that may not be needed (a gate not decided yet): a worker with nothing else to do
    starts them, nobody else does, until a plain ``submit`` of the same keys makes them needed or
    :meth:`cancel` drops them (stopping them if they run: what a dropped run did is not charged to
    the submission). ``poll()`` hands queued runs to free workers without waiting (call it between
    the grading's own steps); ``take(keys)`` waits for those runs and returns their results by key
    (a worker that died leaves its run to this process; a task that raised in a worker raises
    :class:`TaskRaised`). ``started(key)`` is called here as a run starts. Leaving the ``with``
    block ends the workers (at once when leaving on an exception: Ctrl-C, a batch stopping).
    """

    def __init__(self, module: Any, tasks: Mapping[Any, Callable[[], Any]], *, jobs: int | None = None,
                 started: Callable[[Any], None] | None = None):
        self.module, self.tasks = module, dict(tasks)
        self.started = started or (lambda _k: None)
        self.jobs = default_jobs() if jobs is None else max(1, int(jobs))
        #: no workers will be forked (one job, or nothing to fork them from): every run goes here,
        #: in the order submitted, so a caller can submit in a serial grade's order
        self.serial = self.jobs <= 1 or not can_fork_workers(module)
        self.queue: list[Any] = []
        self.maybe: list[Any] = []  # speculative runs not started yet
        self.speculative: set[str] = set()  # wire keys submitted speculatively, not needed yet
        self.results: dict[str, dict[str, Any]] = {}  # wire key -> the worker's reply
        self.here: list[Any] = []  # runs left to this process (no worker, or its worker died)
        self.workers: dict[socket.socket, tuple[int, Any]] = {}  # link -> (pid, key running or None)
        self.sel = selectors.DefaultSelector()
        self.forked = False
        self.submitted: set[str] = set()

    # --- workers ------------------------------------------------------------------------------
    def _start_workers(self, n: int) -> None:
        self.forked = True
        if n <= 1 or not can_fork_workers(self.module):
            return
        for _ in range(n):
            mine, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
            ctrl_mine, ctrl_theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
            try:
                reply = self.module._zygote._control({"op": ZYGOTE_CHANNEL}, [ctrl_theirs.fileno()])
            except ChannelError:
                reply = {}
            ctrl_theirs.close()
            if not reply.get("ok"):
                mine.close(), theirs.close(), ctrl_mine.close()
                return
            with warnings.catch_warnings():
                # 3.12+ warns on fork with threads: ours (a sandbox's output reader) hold nothing the worker uses
                warnings.simplefilter("ignore", DeprecationWarning)
                pid = os.fork()
            if pid == 0:  # the worker
                mine.close()
                for other in list(self.workers):
                    other.close()
                _worker(self.module, self.tasks, theirs, ctrl_mine)
            theirs.close()
            ctrl_mine.close()
            self.workers[mine] = (pid, None)
            self.sel.register(mine, selectors.EVENT_READ)

    def _dispatch(self) -> None:
        for link, (pid, running) in list(self.workers.items()):
            if running is not None or not (self.queue or self.maybe):
                continue
            key = self.queue.pop(0) if self.queue else self.maybe.pop(0)
            if _wire_key(key) not in self.speculative:  # a speculative run says so once it is needed
                self.started(key)
            self.workers[link] = (pid, key)
            try:
                _send(link, [key, self.module.wall_used])
            except OSError:
                self._lost(link)

    def _lost(self, link: socket.socket, kill: bool = False) -> None:
        """A worker gone (or, ``kill``, stopped): its run is left to this process, and it gets no more."""
        pid, key = self.workers.pop(link)
        self.sel.unregister(link)
        link.close()
        if kill:
            _kill(pid)
        _reap(pid)
        if key is not None:
            self.here.append(key)

    def _collect(self, timeout: float | None) -> None:
        for sel_key, _events in self.sel.select(timeout):
            link = sel_key.fileobj
            pid, key = self.workers[link]
            try:
                reply = _recv(link)
            except (ChannelError, OSError, ValueError):
                self._lost(link)
                continue
            self.results[_wire_key(key)] = reply  # its wall time is charged when it is taken
            self.workers[link] = (pid, None)

    # --- the grading's side -------------------------------------------------------------------
    def submit(self, keys: Sequence[Any], speculative: bool = False) -> None:
        for k in keys:
            wk = _wire_key(k)
            if wk in self.submitted:
                if not speculative and wk in self.speculative:  # needed now
                    self.speculative.discard(wk)
                    if k in self.maybe:
                        self.maybe.remove(k)
                        self.queue.append(k)
                    else:  # started (or done) already
                        self.started(k)
                continue
            self.submitted.add(wk)
            if speculative:
                self.speculative.add(wk)
                self.maybe.append(k)
            else:
                self.queue.append(k)
        if not self.forked:
            self._start_workers(min(self.jobs, len(self.tasks)))
        self.poll()

    def poll(self) -> None:
        if self.workers:
            self._collect(0)
            self._dispatch()

    def cancel(self, keys: Sequence[Any]) -> None:
        """Drop speculative runs that turned out not to be needed (stopped if they run)."""
        for k in keys:
            wk = _wire_key(k)
            if wk not in self.speculative:
                continue
            self.speculative.discard(wk)
            self.submitted.discard(wk)
            self.results.pop(wk, None)
            if k in self.maybe:
                self.maybe.remove(k)
            for link, (pid, running) in list(self.workers.items()):
                if running is not None and _wire_key(running) == wk:
                    self.workers[link] = (pid, None)
                    self._lost(link, kill=True)

    def take(self, keys: Sequence[Any]) -> dict[Any, Any]:
        wanted = {_wire_key(k): k for k in keys}
        unknown = [k for wk, k in wanted.items() if wk not in self.submitted]
        if unknown:
            raise KeyError(f"runs never submitted: {unknown}")
        self.submit(keys)  # whatever was speculative is needed now
        out: dict[Any, Any] = {}
        while True:
            self.poll()
            for wk, k in wanted.items():
                if wk in self.results and k not in out:
                    reply = self.results.pop(wk)
                    if "wall" in reply:  # a worker's run (one run here charged itself)
                        self.module.wall_used += float(reply["wall"])
                    self.submitted.discard(wk)  # taken: a run is taken once
                    if "raised" in reply:
                        raise TaskRaised(*reply["raised"])
                    out[k] = reply["value"]
            if len(out) == len(wanted):
                return out
            if not self.workers:  # nobody else to run them: here, in the order submitted
                self.here += self.queue
                self.queue.clear()
            if self.here:
                k = self.here.pop(0)
                self.started(k)
                self.results[_wire_key(k)] = {"value": self.tasks[k]()}
                continue
            if not self.workers:  # pragma: no cover - a bug of this pool's: say so rather than wait forever
                raise RuntimeError(f"runs nobody will run: {sorted(set(wanted) - set(map(_wire_key, out)))}")
            self._collect(None)

    def close(self, finished: bool = True) -> None:
        for link, (pid, running) in list(self.workers.items()):
            if finished and running is None:  # idle: tell it to go
                try:
                    _send(link, None)
                except OSError:
                    pass
            else:  # interrupted (Ctrl-C, a batch stopping), or a run nobody waits for: stop it now
                _kill(pid)
            link.close()
        for pid, _running in self.workers.values():
            _reap(pid)
        self.workers.clear()
        self.sel.close()

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, exc_type: Any, *_exc: Any) -> None:
        self.close(finished=exc_type is None)


def run_side_by_side(module: Any, tasks: Sequence[Callable[[], Any]], *, jobs: int | None = None,
                     started: Callable[[int], None] | None = None) -> list[Any]:
    """Each task's result (JSON data), in order: up to ``jobs`` at a time in forked workers, or one
    after the other here (see the module docstring). ``started(i)`` is called here as task ``i``
    starts. A task that raises in a worker raises :class:`TaskRaised` here, with its type's name;
    a worker that dies leaves its task to be run here, serially."""
    keys = list(range(len(tasks)))
    with Pool(module, dict(zip(keys, tasks, strict=True)), jobs=jobs, started=started) as pool:
        pool.submit(keys)
        done = pool.take(keys)
    return [done[k] for k in keys]


def _reap(pid: int) -> None:
    """Wait for a worker (it exits once told to, or once its socket closes); kill it if it lingers."""
    import time

    deadline = time.monotonic() + 5.0
    while True:
        try:
            got, _status = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            return
        if got == pid:
            return
        if time.monotonic() > deadline:
            _kill(pid)
            deadline = float("inf")
        time.sleep(0.005)


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


__all__ = ["JOBS_ENV", "Pool", "TaskRaised", "can_fork_workers", "default_jobs", "run_side_by_side"]
