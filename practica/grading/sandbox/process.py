"""Start the sandboxed child that runs student code, isolated and limited; talk to it over a socket.

The trust boundary: student code runs only in a child process (:mod:`practica.grading.sandbox._child`),
and the grader computes every verdict from plain data the child sends back. This module starts
that child:

- **isolation** with bubblewrap (``bwrap``, Debian's ``bubblewrap``), when it is installed: an
  empty root with the Python environment (``/usr``, the venv, practica's package) read-only,
  the student's own files read-only at ``/submission``, a private size-limited ``/tmp`` as the
  only writable place, no network, its own PID, IPC and user namespaces, no capabilities, and
  ``--die-with-parent``: every process the child starts (a double-forked daemon too) dies with
  the sandbox (root: it also runs as ``nobody`` when that user can read Python, or else in a
  ``pids`` cgroup, because RLIMIT_NPROC does not apply to root). Not visible: the course's sources,
  hidden scenarios, the rubric, the report, the grader's command line, nor practica's navigation and drawing
  code and the reference package (empty folders over them; :mod:`.guard` answers their names).
- **hard limits** (soft = hard, so the child cannot raise them; CPU: SIGXCPU at the soft limit, the
  hard one a second later): address space, CPU seconds, processes, file size, open files, no core
  dumps; output is captured with a cap.

Without bwrap (a student's laptop) the child still runs with the limits (on Linux), in its own
session, and :attr:`Child.isolation` says ``"none"``; ``practica grade --require-isolation`` refuses that.
:func:`.bwrap.isolation_status` says why, in words the report uses.

Nothing here is POSIX-only without a fallback (:mod:`practica.grading.portable` asks the interpreter what it
offers): where ``resource`` is missing (Windows), and off Linux, the child runs without hard limits
and the report says so; where file descriptors cannot be passed (no ``AF_UNIX``) the child connects
back over loopback with a token; without ``fork`` (and off Linux) there is no zygote (a fresh child
per request); where ``os.killpg`` is missing the child is killed as a tree (Windows:
``taskkill /T``) or alone. The bwrap command is built by :mod:`.bwrap`; the processes a grading
leaves are found and reaped by :mod:`.reaper`.

The grader reaches the child through :class:`practica.grading.sandbox.remote.RemoteModule` (the
student's module: pure calls and node runs); there is no other way in.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from practica.backends.wire import (
    ZYGOTE_FORK,
    ZYGOTE_KILL,
    ZYGOTE_STATUS,
    ChannelError,
    printable,
    recv_control,
    recv_frame,
    send_control,
    send_frame,
)

from .. import portable
from . import bwrap, reaper

#: default limits; ``practica grade --timeout`` overrides the wall time per item
DEFAULT_TIMEOUT_S = 60.0
DEFAULT_MEMORY_MB = 2048
#: how much of the child's stdout + stderr is kept (the end: tracebacks are at the end)
OUTPUT_LIMIT = 20_000
#: where the student's files appear inside the sandbox
SUBMISSION_MOUNT = "/submission"
NOBODY = 65534


class IsolationUnavailable(RuntimeError):
    """``require_isolation`` was asked for and bubblewrap cannot run here."""


@dataclass(frozen=True)
class Limits:
    """Hard resource limits of one child (soft = hard)."""

    memory_mb: int | None = DEFAULT_MEMORY_MB  #: address space
    cpu_s: int = 300                            #: CPU seconds (a busy loop dies even if the wall budget is generous)
    nproc: int = 64                             #: processes/threads beyond what the user already runs
    fsize_mb: int = 64                          #: largest file it may write
    nofile: int = 256                           #: open file descriptors
    scratch_mb: int = 64                        #: size of its private /tmp (bwrap only)


def _user_processes(uid: int) -> int:
    n = 0
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/status", encoding="ascii", errors="replace") as f:
                    for line in f:
                        if line.startswith("Uid:"):
                            n += int(line.split()[1]) == uid
                            break
            except OSError:
                continue
    return n


PIDS_CGROUP_V1 = Path("/sys/fs/cgroup/pids")


def _pids_cgroup(limit: int) -> Path | None:
    """A fresh cgroup (v1 ``pids`` controller) capping the child's tasks at ``limit``, when this
    process may make one (root, where RLIMIT_NPROC does not apply); None otherwise."""
    import uuid

    if not portable.is_root() or not (PIDS_CGROUP_V1 / "cgroup.procs").exists():
        return None
    group = PIDS_CGROUP_V1 / f"practica-{uuid.uuid4().hex[:12]}"
    try:
        group.mkdir()
        (group / "pids.max").write_text(str(limit))
    except OSError:
        try:
            group.rmdir()
        except OSError:
            pass
        return None
    return group


def _remove_cgroup(group: Path | None) -> None:
    if group is None:
        return
    for _ in range(50):  # its tasks are being killed; the directory goes once they are gone
        try:
            group.rmdir()
            return
        except OSError:
            time.sleep(0.02)


def _preexec(limits: Limits, drop_to: int | None, cgroup: Path | None = None) -> Callable[[], None] | None:
    """Runs in the forked child before exec: the cgroup, the limits, then (root under bwrap) become
    nobody. None where there is nothing to do (no limits here: the report says so) or no
    ``preexec_fn`` (Windows)."""
    limited = portable.rlimits_available()
    if os.name != "posix" or not (limited or drop_to is not None or cgroup is not None):
        return None
    nproc = 0
    if limited:
        uid = drop_to if drop_to is not None else os.getuid()
        # RLIMIT_NPROC counts every process of the real uid: allow the ones that already exist
        nproc = limits.nproc + (_user_processes(uid) if os.path.isdir("/proc") else 0)

    def setup() -> None:
        if cgroup is not None:
            with open(cgroup / "cgroup.procs", "w") as f:
                f.write(str(os.getpid()))
        if limited:
            import resource  # Linux here (portable.rlimits_available)

            def hard(which: int, value: int) -> None:
                resource.setrlimit(which, (value, value))

            hard(resource.RLIMIT_CORE, 0)
            if limits.memory_mb:
                hard(resource.RLIMIT_AS, int(limits.memory_mb) * 1024 * 1024)
            # SIGXCPU at the soft limit names the cause; the hard one (a second later) cannot be lifted
            resource.setrlimit(resource.RLIMIT_CPU, (int(limits.cpu_s), int(limits.cpu_s) + 1))
            hard(resource.RLIMIT_FSIZE, int(limits.fsize_mb) * 1024 * 1024)
            hard(resource.RLIMIT_NOFILE, int(limits.nofile))
            hard(resource.RLIMIT_NPROC, nproc)
        if drop_to is not None:
            os.setgroups([])
            os.setgid(drop_to)
            os.setuid(drop_to)

    return setup


class _Tail(threading.Thread):
    """Reads the child's output and keeps its end (a chatty child cannot fill the grader's memory)."""

    def __init__(self, stream: Any):
        super().__init__(daemon=True, name="practica-sandbox-output")
        self.stream, self.buf, self.total = stream, bytearray(), 0

    def run(self) -> None:
        while True:
            chunk = self.stream.read1(65536) if hasattr(self.stream, "read1") else self.stream.read(65536)
            if not chunk:
                return
            self.total += len(chunk)
            self.buf += chunk
            if len(self.buf) > 2 * OUTPUT_LIMIT:
                del self.buf[:-OUTPUT_LIMIT]

    def text(self) -> str:
        data = bytes(self.buf[-OUTPUT_LIMIT:]).decode("utf-8", errors="replace")
        return ("[... output truncated ...]\n" + data) if self.total > OUTPUT_LIMIT else data


class Child:
    """One sandboxed child process and the socket to it. Never trusts what comes back.

    ``mounts`` maps paths inside the sandbox to host directories shown read-only (with bwrap;
    without it the child simply sees the host, and ``translate`` maps the paths back).
    """

    def __init__(self, mounts: dict[str, Path] | None = None, *, limits: Limits | None = None,
                 isolation: str = "auto", zygote: bool = False):
        self.limits = limits or Limits()
        self.zygote = zygote
        self.mounts = {k: Path(v).resolve() for k, v in (mounts or {}).items()}
        exe = bwrap.bwrap_path() if isolation in ("auto", "bwrap") else None
        if isolation == "bwrap" and exe is None:
            raise IsolationUnavailable("bubblewrap (bwrap) is not installed or cannot create namespaces here: "
                                       "install it (sudo apt-get install bubblewrap) or grade without "
                                       "--require-isolation")
        self.isolation = "bwrap" if exe else "none"
        if zygote and not portable.zygote_available():
            raise ValueError("no zygote here (it needs fork and Unix sockets): start a plain Child")
        #: hard resource limits were set on the child (not where ``resource`` is missing: Windows)
        self.limited = portable.rlimits_available()
        # the child's socket: a Unix socket handed over as a file descriptor, or (Windows) a
        # loopback connection the child makes back, proved by a token on its stdin
        self._rendezvous: portable.Rendezvous | None = None
        self.sock: socket.socket | None
        if portable.fd_passing_available():
            # a zygote's control socket keeps message boundaries (each request may carry a socket)
            parent, child = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET if zygote else socket.SOCK_STREAM)
            self.sock = parent
            fd: int | None = child.fileno()
            child_args = ["--zygote", str(fd)] if zygote else [str(fd)]
        else:
            child = None
            fd = None
            self.sock = None  # connected on first use (:meth:`_connected`)
            self._rendezvous = portable.Rendezvous()
            child_args = self._rendezvous.child_args()
        root = portable.is_root()
        drop = NOBODY if exe and root and bwrap.nobody_can_run(tuple(self.mounts.values())) else None
        # RLIMIT_NPROC ignores root: root drops to nobody, or else caps the tasks with a pids cgroup
        self._cgroup = _pids_cgroup(self.limits.nproc) if root and drop is None else None
        #: whether the process limit holds (see above)
        self.nproc_limited = self.limited and (not root or drop is not None or self._cgroup is not None)
        if exe:
            cmd = bwrap.bwrap_command(exe, self.mounts, self.limits, child_args)
            env = bwrap.child_env()  # also what bwrap itself sees: none of the grader's environment
        else:
            cmd = [sys.executable, "-m", "practica.grading.sandbox._child", *child_args]
            env = {**bwrap.child_env(), "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
            if os.environ.get("PYTHONPATH"):  # the child imports the same practica as the grader
                env["PYTHONPATH"] = os.environ["PYTHONPATH"]
            env.pop("PRACTICA_BACKEND")
        self.t0 = time.monotonic()
        options: dict[str, Any] = dict(portable.popen_group_options())
        if fd is not None:
            options["pass_fds"] = (fd,)
        preexec = _preexec(self.limits, drop, self._cgroup)
        if preexec is not None:
            options["preexec_fn"] = preexec
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE if self._rendezvous else subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                                     cwd=None if exe else str(self._scratch()), **options)
        if child is not None:
            child.close()
        if self._rendezvous is not None:
            self._rendezvous.handshake(self.proc)
        self._tail = _Tail(self.proc.stdout)
        self._tail.start()

    #: wall seconds a child that connects back (no fd passing) may take to start and connect
    CONNECT_BUDGET_S = 30.0

    def _connected(self) -> socket.socket:
        """The socket to the child; where the child connects back, wait for it (once)."""
        if self.sock is None:
            if self._rendezvous is None:
                raise ChannelError("the channel to the sandboxed child is closed")
            self.sock = self._rendezvous.accept(self.proc, self.CONNECT_BUDGET_S)
            self._rendezvous = None
            if self.sock is None:
                raise ChannelError("the sandboxed child did not connect back")
        return self.sock

    def _scratch(self) -> Path:
        import tempfile

        self._tmp = tempfile.mkdtemp(prefix="practica-child-")
        return Path(self._tmp)

    def path(self, inside: str) -> str:
        """A path as the child sees it (bwrap) or as it is on the host (no isolation)."""
        if self.isolation == "bwrap":
            return inside
        for mount, host in self.mounts.items():
            if inside == mount or inside.startswith(mount + "/"):
                return str(host) + inside[len(mount):]
        return inside

    # --- talking ---------------------------------------------------------------------------------
    def send(self, obj: Any, records: bytes | None = None) -> None:
        """Send a request with a fresh unguessable id: only an answer echoing it is accepted, so
        frames the child wrote before it was asked (forged answers queued at import) are refused.
        ``records``: a step's messages (:func:`~practica.backends.wire.encode_record`)."""
        import secrets

        self._nonce = obj["id"] = secrets.token_hex(12)
        send_frame(self._connected(), obj, records)

    def recv(self, timeout: float | None) -> Any:
        reply = recv_frame(self._connected(), timeout)
        if not isinstance(reply, dict) or reply.get("id") != getattr(self, "_nonce", None):
            raise ChannelError("the child sent an answer to a question it was not asked (a forged frame?)")
        return reply

    def request(self, obj: Any, timeout: float) -> Any:
        """Send ``obj`` and wait up to ``timeout`` wall seconds for the answer (ChannelError if none)."""
        self.send(obj)
        return self.recv(timeout)

    @property
    def output(self) -> str:
        return self._tail.text()

    # --- a zygote: children forked from a warm interpreter inside the same sandbox ----------------
    def _control(self, obj: dict[str, Any], fds: list[int] | None = None, timeout: float = 20.0) -> dict[str, Any]:
        try:
            send_control(self.sock, obj, fds)
            out, _ = recv_control(self.sock, timeout)
        except ChannelError as exc:
            raise ChannelError(f"the sandbox's zygote is gone: {exc}") from None
        if not isinstance(out, dict):
            raise ChannelError("the sandbox's zygote answered garbage")
        return out

    def fork(self) -> ForkedChild:
        """A fresh child forked from this zygote (warm imports: no interpreter start-up), in the same
        sandbox and limits, talking over its own socket."""
        parent, child = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            reply = self._control({"op": ZYGOTE_FORK}, [child.fileno()])
        finally:
            child.close()
        pid = reply.get("pid")
        if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 1:
            parent.close()
            raise ChannelError("the sandbox's zygote could not fork")
        return ForkedChild(self, parent, pid)

    def exit_reason(self) -> str:
        """Why the child is gone (or silent), in a student's words."""
        rc = self.proc.poll()
        if rc is None:
            return ""
        return self._reason(rc)

    def _reason(self, rc: int) -> str:
        if os.name == "nt" and rc & 0xC0000000 == 0xC0000000:  # an NTSTATUS error: 0xC0000005 access violation
            return f"the Python process crashed (Windows status {rc & 0xFFFFFFFF:#010x})"
        if rc < 0 or (rc > 128 and os.name == "posix"):
            sig = -rc if rc < 0 else rc - 128
            try:
                name = signal.Signals(sig).name
            except ValueError:
                name = f"signal {sig}"
            if sig == portable.signal_number("SIGXCPU"):
                return f"it used up its CPU time ({self.limits.cpu_s} s) and was stopped"
            if sig == portable.signal_number("SIGXFSZ"):
                return f"it wrote a file larger than {self.limits.fsize_mb} MB and was stopped"
            if sig == signal.SIGSEGV:
                return "the Python process crashed with SIGSEGV (a C extension or ctypes misuse)"
            if sig == portable.signal_number("SIGKILL") and self.limits.memory_mb and self.limited:
                return f"the process was killed (SIGKILL), most likely for using too much memory " \
                       f"(limit {self.limits.memory_mb} MB)"
            return f"the Python process crashed with {name}"
        if "MemoryError" in self.output:
            return f"it ran out of memory (limit {self.limits.memory_mb} MB)"
        return (f"the process ended (exit status {rc}) without answering: os._exit() or sys.exit() at import "
                "time? code the grader calls must return, never exit")

    def close(self) -> None:
        """Kill the child and everything it started (its namespace or its session), and reap it.

        Under bwrap the sandbox is two processes: bwrap itself and, in the new PID namespace, its
        child (the namespace's init). That one is killed first: the kernel then kills and reaps
        everything in the namespace, and bwrap, still alive, reaps it and exits. Killing bwrap
        first instead would orphan its child, which then lingers as ``[bwrap] <defunct>`` until
        whoever inherits it (init, or nobody in a container) reaps it."""
        if self.sock is not None:
            try:
                self.sock.close()
            except OSError:
                pass
        if self._rendezvous is not None:
            self._rendezvous.close()
        if self.isolation == "bwrap":
            for pid in reaper.children(self.proc.pid):
                reaper.kill(pid)
            try:
                self.proc.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                pass
        portable.kill_tree(self.proc)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:  # pragma: no cover - a zombie we cannot reap
            pass
        self._tail.join(timeout=2)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        if getattr(self, "_tmp", None):
            shutil.rmtree(self._tmp, ignore_errors=True)
        _remove_cgroup(self._cgroup)

    def __enter__(self) -> Child:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class ForkedChild(Child):
    """A child forked by a zygote :class:`Child`: same sandbox, same limits, its own socket."""

    def __init__(self, zygote: Child, sock: socket.socket, pid: int):  # noqa: D107 - no Child.__init__
        self.zygote_of, self.sock, self.pid = zygote, sock, pid
        self.limits, self.mounts, self.isolation = zygote.limits, zygote.mounts, zygote.isolation
        self.nproc_limited, self.limited = zygote.nproc_limited, zygote.limited
        self._rendezvous = None
        self._status: int | None = None

    @property
    def output(self) -> str:
        return self.zygote_of.output

    def exit_reason(self) -> str:
        if self._status is None:
            try:
                reply = self.zygote_of._control({"op": ZYGOTE_STATUS, "pid": self.pid})
            except ChannelError:
                return self.zygote_of.exit_reason() or "the sandbox ended"
            st = reply.get("status")
            if not isinstance(st, int) or isinstance(st, bool):
                return ""
            self._status = st
        return self._reason(self._status)

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass
        try:
            self.zygote_of._control({"op": ZYGOTE_KILL, "pid": self.pid})
        except ChannelError:
            pass


# ----------------------------------------------------------------------------------- child text
def error_text(err: dict[str, Any], memory_mb: int | None = None) -> str:
    """One line from a child's error record (validated: only strings of bounded length)."""
    def s(k: str) -> str:
        v = err.get(k) if isinstance(err, dict) else None
        return printable(v[:300]) if isinstance(v, str) else ""

    kind, typ, msg, at = s("kind"), s("type") or "Error", s("message"), s("where")
    if kind == "exit":
        return f"called sys.exit({msg}) at {at}; code the grader calls must return, not exit"
    if kind == "memory":
        limit = f" ({memory_mb} MB)" if memory_mb else ""
        return f"MemoryError at {at}: it tried to allocate more than the memory limit{limit}"
    if kind == "bad-result":
        return msg
    return f"{typ}{': ' + msg if msg else ''}" + (f" (at {at})" if at else "")


__all__ = ["DEFAULT_MEMORY_MB", "DEFAULT_TIMEOUT_S", "SUBMISSION_MOUNT", "Child", "ForkedChild",
           "IsolationUnavailable", "Limits", "error_text", "printable"]
