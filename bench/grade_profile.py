"""Where the seconds of one ``practica grade`` go, on both sides of the sandbox, against the
simulator's own speed measured in the same run.

    .venv/bin/python bench/grade_profile.py [SUBMISSION] [--repeat 3] [--jobs 1,auto]

SUBMISSION (default ``tests/data/submissions/honest_tuples_tf``: every check and every bundled
scenario runs) is graded with a fixed course key and the default rubric, ``--repeat`` times per
way (``--jobs``: how many node runs side by side; a grader without them has one way), the ways
interleaved so that a load spike hits them alike; the medians are printed. The script checks that
every run gave the same items. Printed:

- per way: wall seconds, the CPU seconds of the grading process, of its worker processes and of
  the sandbox (sampled from /proc by a process of its own), the wall seconds nobody of the grading
  was computing (the socket's round trips, the sandbox's start; on a busy machine, also the time
  the others took the cores), and the grading's real-time factor (simulated s / wall s);
- the simulator's own real-time factor on ``mvsim_slam`` with the full node (as
  ``bench/sim_speed.py`` measures it), before, between and after the grades of this run, and the
  grading's fraction of it (the issue's target: 0.3);
- from one more grade with timers around the grader's functions (they cost it some CPU, so not
  in the figures above): each phase (the pure-piece checks, the node checks on the harness, the
  drives, the steering gate, the scenarios) with its wall and simulated seconds, and the sandbox
  and the wire: the sandbox's start, forks, module loads, pure calls, lockstep round trips, the
  wall seconds the grader waited for the child and spent sending.

Run it at an older commit too (copy the file there and use that commit's venv) for the profile
before. A bench, not a test: wall time on a shared machine is a figure (the load is printed with it).
"""

from __future__ import annotations

import argparse
import collections
import inspect
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import practica  # noqa: E402
from practica.backends import channel  # noqa: E402
from practica.grading.grader import grade  # noqa: E402
from practica.grading.sandbox import bridge, process, remote  # noqa: E402
from practica.grading.sandbox.bwrap import isolation_available  # noqa: E402
from practica.msgs import LaserScan, Odometry  # noqa: E402
from practica.node import context as node_context  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SUBMISSION = ROOT / "tests" / "data" / "submissions" / "honest_tuples_tf"
TICKS = os.sysconf("SC_CLK_TCK")
KEY = b"bench-profile-course-key-0123456"


SAMPLER = r"""
import os, sys, time
root, me, ticks = int(sys.argv[1]), os.getpid(), os.sysconf("SC_CLK_TCK")
last, inside = {}, set()
def kids(pid):
    out = []
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/children") as f:
                out += [int(c) for c in f.read().split()]
    except OSError:
        pass
    return out
def sample():
    todo, seen = [(c, False) for c in kids(root) if c != me], set()
    while todo:
        pid, sandboxed = todo.pop()
        if pid in seen:
            continue
        seen.add(pid)
        try:
            with open(f"/proc/{pid}/stat") as f:
                rest = f.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read()
        except OSError:
            continue
        sandboxed = sandboxed or b"bwrap" in cmd or b"practica.grading.sandbox._child" in cmd
        if sandboxed:
            inside.add(pid)
        todo += [(c, sandboxed) for c in kids(pid)]
        last[pid] = (int(rest[11]) + int(rest[12])) / ticks
import select
while not select.select([sys.stdin], [], [], 0.02)[0]:
    sample()
sample()
print(sum(v for p, v in last.items() if p not in inside), sum(v for p, v in last.items() if p in inside))
"""


class DescendantCPU:
    """CPU seconds of this process's descendants during one grade: the grader's worker processes
    apart from the sandbox (bubblewrap and everything under it, or the children of a sandbox
    without bubblewrap). Sampled from /proc by a process of its own every 20 ms (the last value
    per pid: a killed sandbox's processes are never reaped by this one, so rusage misses them),
    so the sampling costs the grading process nothing."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", SAMPLER, str(os.getpid())], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)

    def stop(self) -> tuple[float, float]:
        """(the grader's workers' CPU seconds, the sandbox's)."""
        out, _ = self.proc.communicate("stop\n", timeout=60)
        workers, kids = (float(x) for x in out.split())
        return workers, kids


class Probe:
    """Counters and timers around the grader's functions (installed for one grade, then removed)."""

    def __init__(self) -> None:
        self.count: collections.Counter[str] = collections.Counter()
        self.secs: collections.Counter[str] = collections.Counter()
        self.sim_s: collections.Counter[str] = collections.Counter()
        self.phase_wall: collections.Counter[str] = collections.Counter()
        self.phase = "start"
        self.t_phase = time.perf_counter()
        self.saved: list[tuple[Any, str, Any]] = []

    def set_phase(self, msg: str) -> None:
        now = time.perf_counter()
        self.phase_wall[self.phase] += now - self.t_phase
        self.phase, self.t_phase = _phase_of(msg, self.phase), now

    def wrap(self, owner: Any, name: str, label: str, *, timed: bool = True) -> None:
        real = getattr(owner, name)
        self.saved.append((owner, name, real))
        probe = self

        def wrapper(*a: Any, **k: Any) -> Any:
            probe.count[label] += 1
            if not timed:
                return real(*a, **k)
            t = time.perf_counter()
            try:
                return real(*a, **k)
            finally:
                probe.secs[label] += time.perf_counter() - t

        setattr(owner, name, wrapper)

    def install(self, hot: bool) -> None:
        """Phases and simulated seconds always (cheap); with ``hot``, the timers around the
        sandbox and the wire too (they cost the grading some CPU: only for the breakdown)."""
        probe = self
        real_shutdown = node_context.Context.shutdown
        self.saved.append((node_context.Context, "shutdown", real_shutdown))

        def shutdown(ctx: Any) -> None:
            if not ctx._closed and ctx.backend_name == "sim":
                probe.sim_s[probe.phase] += ctx.now()
            real_shutdown(ctx)

        node_context.Context.shutdown = shutdown
        if not hot:
            return
        self.wrap(process.Child, "__init__", "sandbox start (bwrap + Python + imports)")
        self.wrap(process.Child, "fork", "zygote fork")
        self.wrap(remote.RemoteModule, "spawn", "fork + module load")
        self.wrap(remote.RemoteModule, "call", "pure call (round trip)")
        self.wrap(bridge.NodeBridge, "_receive", "lockstep wait for the child")
        self.wrap(bridge.NodeBridge, "_tick", "lockstep tick (grader side, incl. wait)")
        real_send, real_recv = channel.send_frame, channel.recv_frame
        for mod in (channel, process):
            self.saved += [(mod, "send_frame", mod.send_frame), (mod, "recv_frame", mod.recv_frame)]

        def send_frame(sock: Any, obj: Any, *rest: Any) -> None:
            probe.count["frames sent (encode + send)"] += 1
            t = time.perf_counter()
            real_send(sock, obj, *rest)
            probe.secs["frames sent (encode + send)"] += time.perf_counter() - t

        def recv_frame(sock: Any, timeout: float | None = None, **kw: Any) -> Any:
            probe.count["frames received"] += 1
            return real_recv(sock, timeout, **kw)

        for mod in (channel, process):
            mod.send_frame, mod.recv_frame = send_frame, recv_frame

    def remove(self) -> None:
        for owner, name, real in reversed(self.saved):
            setattr(owner, name, real)
        self.saved.clear()


def _phase_of(msg: str, current: str) -> str:
    if "scenario" in msg and "check" not in msg:
        return "scenarios"
    if "steer" in msg:
        return "steering gate"
    if "check drive_" in msg:
        return "drives (checks)"
    if "check" in msg:
        key = msg.rsplit("check ", 1)[-1]
        pure = {"beam_angles", "projection", "repulsion", "attraction"}
        return "pure-piece checks" if key in pure else "node checks (harness)"
    if "importing" in msg:
        return "sandbox + import"
    return current if current != "start" else "other"


def mvsim_slam_rtf(seconds: float = 10.0) -> float:
    """The simulator's real-time factor on mvsim_slam with the full node (``bench/sim_speed.py``)."""
    ctx = practica.connect("sim", world="mvsim_slam", seed=0)
    try:
        client = ctx.create_node("client")
        for name, vehicle in ctx.sim.simulator.vehicles.items():
            for laser in vehicle.lasers:
                client.create_subscription(LaserScan, ctx.sim.topic(name, laser), lambda m: None, 10)
            client.create_subscription(Odometry, ctx.sim.topic(name, "base_pose_ground_truth"), lambda m: None, 10)
            vehicle.set_twist(0.5, 0.2)
        ctx.spin_for(0.5)
        chunks = []
        for _ in range(max(3, int(seconds / 2.0))):
            t0 = time.perf_counter()
            ctx.spin_for(2.0)
            chunks.append(time.perf_counter() - t0)
        return 2.0 / statistics.median(chunks)
    finally:
        ctx.shutdown()


def one_grade(folder: Path, jobs: int | None, hot: bool = False) -> dict[str, Any]:
    probe = Probe()
    probe.install(hot)
    kw: dict[str, Any] = {}
    if jobs is not None and "jobs" in inspect.signature(grade).parameters:
        kw["jobs"] = jobs
    load = os.getloadavg()[0]
    watch = DescendantCPU()
    t, c = time.perf_counter(), time.process_time()
    try:
        report = grade(folder, course_key=KEY, progress=probe.set_phase, **kw)
    finally:
        probe.set_phase("end")
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        workers, kids = watch.stop()
        probe.remove()
    items = [(i.id, i.points, i.status, i.feedback) for i in report.items]
    return {"wall": wall, "cpu": cpu, "workers": workers, "kids": kids, "items": items, "probe": probe,
            "sim": sum(probe.sim_s.values()), "load": load}


def _median_run(runs: list[dict[str, Any]]) -> dict[str, Any]:
    return sorted(runs, key=lambda r: r["wall"])[len(runs) // 2]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("submission", nargs="?", default=str(SUBMISSION))
    ap.add_argument("--repeat", type=int, default=3, help="grades per way (the median is printed)")
    ap.add_argument("--jobs", default="1,auto",
                    help="the ways to grade: node runs side by side, comma-separated (auto: the grader's default)")
    args = ap.parse_args(argv)
    ways = [None if j.strip() == "auto" else int(j) for j in args.jobs.split(",")]
    if "jobs" not in inspect.signature(grade).parameters:
        ways = [None]  # a grader without runs side by side: one way
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} on {os.cpu_count()} cores; "
          f"isolation {'bwrap' if isolation_available() else 'none'}")
    rtfs = [mvsim_slam_rtf()]
    results: dict[str, list[dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "assignments"
        shutil.copytree(args.submission, folder, ignore=shutil.ignore_patterns("__pycache__"))
        one_grade(folder, 1)  # warm: the first grade of a process pays imports the others do not
        for _ in range(max(1, args.repeat)):  # interleaved: a load spike hits every way alike
            for jobs in ways:
                results.setdefault("auto" if jobs is None else str(jobs), []).append(one_grade(folder, jobs))
            rtfs.append(mvsim_slam_rtf())
        breakdown = one_grade(folder, 1, hot=True)
    rtf = statistics.median(rtfs)
    first = next(iter(results.values()))[0]["items"]
    if any(r["items"] != first for runs in results.values() for r in runs) or breakdown["items"] != first:
        print("the runs gave different items", file=sys.stderr)
        return 1
    sim = breakdown["sim"]  # the same in every way (deterministic); counted where the runs stay in this process
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"\nsimulator alone, mvsim_slam full node: median {rtf:.0f}x real time (each: "
          f"{', '.join(f'{x:.0f}' for x in rtfs)})")
    print(f"one grade of {Path(args.submission).name}: {sim:.1f} s simulated, {len(first)} items, identical in every run\n")
    print("way       wall s (median; runs)          grader CPU  its workers  sandbox CPU  idle   grading RTF  / simulator")
    for way, runs in results.items():
        med = _median_run(runs)
        walls = ", ".join(f"{r['wall']:.2f}" for r in runs)
        busy = med["cpu"] + med["workers"] + med["kids"]
        print(f"jobs={way:5s} {med['wall']:6.2f} ({walls:20s})  {med['cpu']:9.2f}  {med['workers']:10.2f}  "
              f"{med['kids']:10.2f}  {max(0.0, med['wall'] - busy):5.2f}  {sim / med['wall']:8.1f}x  "
              f"{sim / med['wall'] / rtf:10.3f}   (load {med['load']:.1f})")
    p: Probe = breakdown["probe"]
    print(f"\nbreakdown (jobs=1, with the timers below: wall {breakdown['wall']:.2f} s, grader CPU {breakdown['cpu']:.2f} s, "
          f"sandbox CPU {breakdown['kids']:.2f} s)")
    print("phase                          wall s   simulated s")
    for phase, w in sorted(p.phase_wall.items(), key=lambda kv: -kv[1]):
        if phase in ("end", "start"):
            continue
        print(f"  {phase:28s} {w:7.2f}   {p.sim_s.get(phase, 0.0):8.1f}")
    print("\nsandbox and wire                                 count    wall s")
    for label in sorted(set(p.count) | set(p.secs)):
        print(f"  {label:45s} {p.count[label]:7d}  {p.secs.get(label, 0.0):7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
