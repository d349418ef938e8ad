"""The sandboxed child: ``python -m practica.grading.sandbox._child FD``. Student code runs only here.

It serves requests from the grader over the Unix socket ``FD`` (or, where file descriptors cannot
be passed, Windows: ``--connect HOST:PORT``, a loopback connection it makes back to the grader
with the token it reads on stdin; :mod:`practica.grading.portable`) (the frames, operations, tags
and limits of :mod:`practica.backends.wire`, which the grader shares) and computes no verdict: it loads the student's module, calls
one of its functions on inputs the grader chose and sends back the value as plain data, or runs
the student's node on the channel backend until the grader ends the run. Whatever this process
does (patch practica, forge answers, exit), the grader only ever sees plain data it validates.

Requests (one JSON object each) and answers:

- ``{"op": "load", "path": FILE}`` -> ``{"ok": true, "callables": [...], "params": {...}}``
- ``{"op": "call", "name": F, "args": [...], "kwargs": {...}}`` -> ``{"ok": true, "value": V}``
  or ``{"ok": false, "error": {...}}`` (values encoded by :func:`~practica.backends.wire.encode_value`,
  arguments decoded by :func:`~practica.backends.wire.decode_value`)
- ``{"op": "node", "mode": "controller" | "main", "node_name": N, "factory": F, "state": [A...],
  "kwargs": {...}}`` -> the lockstep steps of :class:`~practica.backends.channel.ChannelBackend`
  until the grader stops, or ``{"op": "error", ...}`` / ``{"op": "ended", ...}`` when the node
  fails or ``main`` returns. ``controller`` builds the node with the module's function ``F``
  (``create_controller`` by default); each step reports the controller's attributes ``A...``,
  those the grader asked for (an assignment declares them: :class:`practica.course.registry.NodeSpec`)
  and no others, as plain data (:func:`state_value`).
"""

from __future__ import annotations

import importlib.util
import os
import selectors
import signal
import socket
import sys
import traceback
from pathlib import Path
from typing import Any

import numpy as np  # noqa: F401 - imported before any student code; forks of the zygote share it copy-on-write

from practica.backends.channel import ChannelBackend, ChannelClosed
from practica.backends.wire import (
    MAX_STATE_BYTES,
    MAX_STATE_NAMES,
    OP_CALL,
    OP_ENDED,
    OP_ERROR,
    OP_EXIT,
    OP_LOAD,
    OP_NODE,
    TAG_REPR,
    ZYGOTE_CHANNEL,
    ZYGOTE_FORK,
    ZYGOTE_KILL,
    ZYGOTE_STATUS,
    ChannelError,
    decode_value,
    dumps,
    encode_value,
    recv_control,
    recv_frame,
    send_control,
    send_frame,
)
from practica.grading.sandbox import guard
from practica.node import context as node_context


# ----------------------------------------------------------------------------------- values
def decode_args(args: list[Any], kwargs: dict[str, Any]) -> tuple[list[Any], dict[str, Any]]:
    """The grader's arguments (:func:`~practica.backends.wire.encode_arg`) back into numpy arrays,
    tuples, mappings and messages: each positional and each keyword value."""
    return [decode_value(v) for v in args], {str(k): decode_value(v) for k, v in kwargs.items()}


# ----------------------------------------------------------------------------------- errors
def where(exc: BaseException) -> str:
    """``file.py:LINE in func`` for the innermost frame in the student's files, or "" when none is:
    a frame of practica, the standard library or a package means nothing to the student, and would
    make the feedback depend on how the grader's own files are laid out."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    stdlib = os.path.dirname(os.__file__)
    pkg = str(Path(__file__).resolve().parents[2])  # practica/ (this file is practica/grading/sandbox/_child.py)
    for fr in reversed(frames):
        f = os.path.abspath(fr.filename)
        if not (f.startswith(stdlib) or f.startswith(pkg) or "site-packages" in f or f.startswith("<")):
            return f"{Path(fr.filename).name}:{fr.lineno} in {fr.name}"
    return ""


def bad_result(exc: BaseException) -> dict[str, Any]:
    """The error record of a value the student's code returned but the wire cannot carry (an int
    beyond a float's range, a cycle, an object that is no data): the code's result, not a raise."""
    return {"type": "BadResult", "kind": "bad-result", "where": "", "not_implemented": None,
            "message": f"the value could not be sent back: {str(exc)[:300]}"}


def describe(exc: BaseException) -> dict[str, Any]:
    """Type, first line, the student's line, and whether a NotImplementedError is behind it."""
    root, seen = exc, 0
    while root.__cause__ is not None and seen < 10:
        root, seen = root.__cause__, seen + 1
    nie, probe, seen = None, exc, 0
    while probe is not None and seen < 10:
        if isinstance(probe, NotImplementedError):
            nie = probe
            break
        probe, seen = probe.__cause__ or probe.__context__, seen + 1
    text = str(root).strip().splitlines()[0][:300] if str(root).strip() else ""
    kind = "memory" if isinstance(root, MemoryError) else ("exit" if isinstance(root, SystemExit) else "exception")
    return {"type": type(root).__name__[:100], "message": text, "where": where(root)[:300], "kind": kind,
            "not_implemented": None if nie is None else (str(nie)[:300] or ""),
            "traceback": "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))[-4000:]}


# ----------------------------------------------------------------------------------- the module
class Agent:
    def __init__(self, sock: socket.socket):
        self.sock = sock
        self.module: Any = None
        self.path = ""
        self.request_id = None
        self.backend: Any = None

    def send(self, obj: Any) -> None:
        """Answer the latest request (its id echoed: the grader accepts nothing else)."""
        obj["id"] = self.backend.reply_id if self.backend is not None else self.request_id
        send_frame(self.sock, obj)

    def load(self, path: str) -> dict[str, Any]:
        self.path = str(Path(path).resolve())
        sys.path.insert(0, str(Path(self.path).parent))  # the student's module may import its siblings
        name = Path(self.path).stem
        spec = importlib.util.spec_from_file_location(name, self.path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import {Path(self.path).name}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        self.module = module
        params = getattr(module, "PARAMS", None)
        return {"ok": True, "callables": sorted(n for n, v in vars(module).items()
                                                if callable(v) and not n.startswith("_"))[:500],
                "params": encode_value(dict(params)) if isinstance(params, dict) else None}

    def call(self, func: Any, args: list[Any], kwargs: dict[str, Any]) -> dict[str, Any]:
        args, kwargs = decode_args(args, kwargs)
        value = func(*args, **kwargs)
        try:
            return {"ok": True, "value": encode_value(value)}
        except (OverflowError, ValueError, TypeError, RecursionError) as exc:
            # the student's function returned, so its code raised nothing: what it returned is no data
            return {"ok": False, "error": bad_result(exc)}

    # --- the node -----------------------------------------------------------------------------
    def run_node(self, mode: str, node_name: str, kwargs: dict[str, Any], factory: str = "create_controller",
                 state: list[str] | None = None) -> None:
        backend = ChannelBackend(self.sock, reply_id=self.request_id)
        self.backend = backend
        node_context.force_backend(backend)
        try:
            if mode == "controller":
                ctx = node_context.Context("channel")
                node = ctx.create_node(node_name)
                ctrl = getattr(self.module, factory)(node, **decode_args([], kwargs)[1])
                names = [n for n in (state or []) if isinstance(n, str) and not n.startswith("_")][:MAX_STATE_NAMES]
                backend.state_of = lambda: controller_state(ctrl, names)
                ctx.spin()
                self.send({"op": OP_ENDED, "why": "the node stopped spinning"})
            else:
                sys.argv = [self.path]
                self.module.main()
                self.send({"op": OP_ENDED, "why": "main() returned"})
        except ChannelClosed:
            return
        except BaseException as exc:  # noqa: BLE001 - everything the student can raise is a result
            self.send({"op": OP_ERROR, "error": describe(exc)})

    def serve(self) -> None:
        while True:
            try:
                req = recv_frame(self.sock)
            except ChannelError:
                return
            op = req.get("op") if isinstance(req, dict) else None
            self.request_id = req.get("id") if isinstance(req, dict) else None
            if op == OP_EXIT:
                return
            try:
                if op == OP_LOAD:
                    reply = self.load(req["path"])
                elif op == OP_CALL:
                    func = getattr(self.module, req["name"], None)
                    if not callable(func):
                        reply = {"ok": False, "error": {"type": "AttributeError", "kind": "missing",
                                                        "message": f"no function {req['name']}", "where": "",
                                                        "not_implemented": None}}
                    else:
                        reply = self.call(func, req.get("args", []), req.get("kwargs", {}))
                elif op == OP_NODE:
                    self.run_node(req["mode"], req.get("node_name", "node"), req.get("kwargs", {}),
                                  factory=str(req.get("factory") or "create_controller"), state=req.get("state"))
                    return  # one run per child: a node's globals must not leak into the next run
                else:
                    reply = {"ok": False, "error": {"type": "ProtocolError", "message": f"unknown op {op!r}",
                                                    "where": "", "kind": "exception", "not_implemented": None}}
            except BaseException as exc:  # noqa: BLE001
                reply = {"ok": False, "error": describe(exc)}
            try:
                self.send(reply)
            except (ChannelError, TypeError, ValueError) as exc:
                self.send({"ok": False, "error": bad_result(exc)})


def state_value(value: Any) -> Any:
    """One state attribute as plain data (:func:`encode_value`), or a tag when it is too large: the
    grader asked for a few numbers, not for whatever the student stored there."""
    try:
        encoded = encode_value(value)
        if len(dumps(encoded)) > MAX_STATE_BYTES:
            return {TAG_REPR: "too large"}
    except Exception:  # noqa: BLE001 - whatever the student stored there
        return {TAG_REPR: "not data"}
    return encoded


def controller_state(ctrl: Any, names: list[str]) -> dict[str, Any]:
    """The controller's attributes ``names`` (what the grader asked for), as plain data."""
    out: dict[str, Any] = {}
    for name in names:
        try:
            value = getattr(ctrl, name, None)
        except Exception:  # noqa: BLE001 - a property of the student's that raises
            value = None
        out[name] = state_value(value)
    return out


def zygote(fd: int) -> None:
    """Fork fresh agents on request, from an interpreter that has already imported numpy and
    practica (a node run then starts in milliseconds instead of half a second). Requests arrive on
    SOCK_SEQPACKET sockets: ``fork`` (with the new agent's socket attached), ``kill`` and
    ``status`` of a pid it forked, and ``channel`` (with another control socket attached: the
    grader's worker processes that run node runs side by side each get one, so that their
    requests and answers never interleave). Each answer goes back on the socket its request came
    on; the first socket closing ends the zygote. Student code never runs in this process."""
    first = socket.socket(fileno=fd)
    channels = selectors.DefaultSelector()
    channels.register(first, selectors.EVENT_READ)
    statuses: dict[int, int] = {}

    def status_of(pid: int, block: bool) -> int | None:
        if pid in statuses:
            return statuses[pid]
        try:
            got, st = os.waitpid(pid, 0 if block else os.WNOHANG)
        except ChildProcessError:
            return statuses.get(pid)
        if got == 0:
            return None
        code = -os.WTERMSIG(st) if os.WIFSIGNALED(st) else os.WEXITSTATUS(st)
        statuses[pid] = code
        return code

    def drop(ctrl: socket.socket) -> None:
        if ctrl is first:
            os._exit(0)
        channels.unregister(ctrl)
        ctrl.close()

    while True:
        for key, _events in channels.select():
            ctrl = key.fileobj
            try:
                req, fds = recv_control(ctrl, fds=True)
            except ChannelError:
                drop(ctrl)
                continue
            if not isinstance(req, dict):
                req = {}
            op = req.get("op")
            if op == ZYGOTE_FORK and fds:
                pid = os.fork()
                if pid == 0:
                    for k in list(channels.get_map().values()):
                        k.fileobj.close()
                    channels.close()
                    os.setsid()  # its own group: the zygote kills it and what it started together
                    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                    try:
                        Agent(socket.socket(fileno=fds[0])).serve()
                    finally:
                        sys.stdout.flush()
                        sys.stderr.flush()
                        os._exit(0)
                for f in fds:
                    os.close(f)
                reply: dict[str, Any] = {"pid": pid}
            elif op == ZYGOTE_CHANNEL and len(fds) == 1:
                channels.register(socket.socket(fileno=fds[0]), selectors.EVENT_READ)
                reply = {"ok": True}
            elif op == ZYGOTE_KILL and isinstance(req.get("pid"), int):
                pid = req["pid"]
                for kill in (os.killpg, os.kill):
                    try:
                        kill(pid, signal.SIGKILL)
                    except (ProcessLookupError, PermissionError):
                        pass
                reply = {"status": status_of(pid, block=True)}
            elif op == ZYGOTE_STATUS and isinstance(req.get("pid"), int):
                reply = {"status": status_of(req["pid"], block=False)}
            else:
                for f in fds:
                    os.close(f)
                reply = {"error": "unknown request"}
            try:
                send_control(ctrl, reply)
            except ChannelError:
                drop(ctrl)


def main(argv: list[str]) -> None:
    guard.install()  # before any student code: practica.nav and the instructor package are not offered
    if argv[1] == "--zygote":
        zygote(int(argv[2]))
        return
    if argv[1] == "--connect":
        from practica.grading.portable import connect_to_grader

        sock = connect_to_grader(argv[2])
    else:
        sock = socket.socket(fileno=int(argv[1]))
    try:
        Agent(sock).serve()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)  # threads the student left running must not keep the process alive


if __name__ == "__main__":
    main(sys.argv)
