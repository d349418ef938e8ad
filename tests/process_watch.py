"""Watching what a command leaves behind: every process it started, however deep, even orphans.

A process whose parent dies is reparented to the nearest "child subreaper" above it, else to
init, and then it no longer shows as anyone's descendant: listing a command's tree after it
exited would miss exactly what it left behind. So the watcher makes itself a subreaper
(Linux ``prctl(PR_SET_CHILD_SUBREAPER)``) while the command runs: whatever the command leaves
comes back to the watcher, as a live process or as a zombie (``<defunct>``) that nobody reaped,
and :meth:`Watch.leftovers` lists both.

Used by tests/test_grading_interrupt.py and bench/batch_interrupt.py. psutil when it is installed,
else /proc.
"""

from __future__ import annotations

import ctypes
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

try:
    import psutil
except ImportError:  # pragma: no cover - psutil is in the test extra, /proc does the same
    psutil = None

_PR_SET_CHILD_SUBREAPER = 36


@dataclass(frozen=True)
class Proc:
    """One process as seen once: its pid, parent, process group, state letter, command line."""

    pid: int
    ppid: int
    pgid: int
    state: str  # "Z" a zombie (exited, not reaped), else the kernel's state letter
    cmdline: str

    @property
    def zombie(self) -> bool:
        return self.state == "Z"


def _read(pid: int) -> Proc | None:
    if psutil is not None:
        try:
            p = psutil.Process(pid)
            with p.oneshot():
                status = p.status()
                try:
                    cmd = " ".join(p.cmdline()) or p.name()
                except (psutil.ZombieProcess, psutil.AccessDenied):
                    cmd = p.name()
                return Proc(pid, p.ppid(), os.getpgid(pid), "Z" if status == psutil.STATUS_ZOMBIE else "R", cmd)
        except (psutil.Error, ProcessLookupError):
            return None
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmd = f.read().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return None
    name = stat[stat.find(b"(") + 1:stat.rfind(b")")].decode(errors="replace")
    fields = stat[stat.rfind(b")") + 2:].split()
    return Proc(pid, int(fields[1]), int(fields[2]), fields[0].decode(), cmd or f"[{name}]")


def processes() -> list[Proc]:
    """Every process visible now."""
    pids = psutil.pids() if psutil is not None else [int(e) for e in os.listdir("/proc") if e.isdigit()]
    return [p for p in map(_read, pids) if p is not None]


def descendants(pid: int) -> list[Proc]:
    """Every process below ``pid`` now (children, their children, ...), zombies included."""
    by_parent: dict[int, list[Proc]] = {}
    for p in processes():
        by_parent.setdefault(p.ppid, []).append(p)
    out, todo = [], [pid]
    while todo:
        for child in by_parent.get(todo.pop(), []):
            out.append(child)
            todo.append(child.pid)
    return out


def _subreaper(on: bool) -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_CHILD_SUBREAPER, int(on), 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_CHILD_SUBREAPER) failed")


class Watch:
    """What is below this process besides what was there when the watch began."""

    def __init__(self) -> None:
        self.before = {p.pid for p in descendants(os.getpid())}
        #: zombies this process inherited and reaped: (pid, command line) of each
        self.reaped: list[Proc] = []

    def leftovers(self) -> list[Proc]:
        """Processes started since the watch began that are still here (live, or zombies left to
        this process), after reaping the zombies among its own children (recorded in :attr:`reaped`,
        so a zombie is reported once, not waited for forever)."""
        me = os.getpid()
        now = [p for p in descendants(me) if p.pid not in self.before]
        for p in now:
            if p.zombie and p.ppid == me:
                try:
                    os.waitpid(p.pid, os.WNOHANG)
                    self.reaped.append(p)
                except ChildProcessError:
                    pass
        return [p for p in descendants(me) if p.pid not in self.before]

    def wait_until_gone(self, timeout: float, allow: set[int] = frozenset()) -> list[Proc]:
        """Poll :meth:`leftovers` until none is left (those in ``allow`` aside) or ``timeout``
        wall seconds pass; returns what is left."""
        deadline = time.monotonic() + timeout
        while True:
            left = [p for p in self.leftovers() if p.pid not in allow]
            if not left or time.monotonic() > deadline:
                return left
            time.sleep(0.05)


@contextmanager
def watching() -> Iterator[Watch]:
    """This process as a subreaper while the body runs (Linux): orphans of what it starts come
    back to it. Afterwards it is an ordinary process again and kills what it still holds."""
    _subreaper(True)
    watch = Watch()
    try:
        yield watch
    finally:
        _subreaper(False)
        for p in watch.leftovers():
            try:
                os.kill(p.pid, 9)
            except (ProcessLookupError, PermissionError):
                pass
        watch.wait_until_gone(5.0)


def group_members(pgid: int) -> list[Proc]:
    """Live (not zombie) processes of process group ``pgid``."""
    return [p for p in processes() if p.pgid == pgid and not p.zombie]
