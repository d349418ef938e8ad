"""Seconds and CPU of one full ``practica grade`` of a complete submission, as it was graded
before (messages forwarded to the child as decimal JSON, the clearance sampled with numpy
expressions) and as it is now (messages as binary records, the clearance compiled), both with
the node runs one at a time (``jobs=1``: ``bench/grade_profile.py`` measures them side by side).

    .venv/bin/python bench/grade_one_submission.py [--repeat 1]

The submission is ``tests/data/submissions/honest_tuples_tf`` (every check and every bundled
scenario runs: the slowest kind; no instructor/ needed), graded with a fixed course key so that
both ways meet the same inputs. Prints per way: wall seconds, the grader's CPU seconds, and the
CPU seconds of the sandboxed children (sampled from /proc: a killed sandbox's processes are never
reaped by this one, so rusage misses them), then the ratios, all measured in the same run (what to
compare on a shared machine). Both ways must give the same items, and the script checks that.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from practica.backends import wire  # noqa: E402
from practica.grading.grader import grade  # noqa: E402
from practica.grading.sandbox import bridge  # noqa: E402
from practica.nav import metrics  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SUBMISSION = ROOT / "tests" / "data" / "submissions" / "honest_tuples_tf"
TICKS = os.sysconf("SC_CLK_TCK")


class DescendantCPU(threading.Thread):
    """CPU seconds of this process's descendants, sampled every 20 ms (the last value per pid)."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.last: dict[int, float] = {}
        self.stop = threading.Event()

    def _children(self, pid: int) -> list[int]:
        out: list[int] = []
        try:
            for tid in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{tid}/children") as f:
                    out += [int(c) for c in f.read().split()]
        except OSError:
            pass
        return out

    def run(self) -> None:
        while not self.stop.wait(0.02):
            todo, seen = self._children(os.getpid()), set()
            while todo:
                pid = todo.pop()
                if pid in seen:
                    continue
                seen.add(pid)
                todo += self._children(pid)
                try:
                    with open(f"/proc/{pid}/stat") as f:
                        fields = f.read().rsplit(")", 1)[1].split()
                    self.last[pid] = (int(fields[11]) + int(fields[12])) / TICKS
                except (OSError, IndexError, ValueError):
                    continue

    def total(self) -> float:
        self.stop.set()
        self.join()
        return sum(self.last.values())


def numpy_clearance(self: metrics.Obstacles, footprint) -> float:
    """The clearance as it was computed before the compiled kernel (numpy expressions)."""
    fp = metrics.np.asarray(footprint, dtype=float).reshape(-1, 2)
    segs, _ = self._candidates(fp)
    if self._inside_grid(fp):
        return 0.0
    return metrics.polygon_clearance(fp, metrics._prune(fp, segs))


def json_record(index: int, msg: object) -> bytes:
    """A step's message as the channel forwarded it before binary records: decimal JSON."""
    payload = wire.dumps(wire.encode_msg(msg))
    return wire._RECORD.pack(index, wire.JSON, len(payload)) + payload  # the wire's record head, a JSON body


def one_grade(folder: Path) -> tuple[float, float, float, list[tuple]]:
    watch = DescendantCPU()
    watch.start()
    t, c = time.perf_counter(), time.process_time()
    report = grade(folder, course_key=b"bench-key-" * 4, sha256="0" * 64, jobs=1)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    items = [(i.id, i.points, i.status, i.feedback) for i in report.items]
    return wall, cpu, watch.total(), items


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="grades per way (the best is kept)")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    binary, compiled = bridge.encode_record, metrics.Obstacles.clearance
    ways = {"before": (json_record, numpy_clearance), "now": (binary, compiled)}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "assignments"
        shutil.copytree(SUBMISSION, folder)
        results = {}
        for way, (encoder, clearance) in ways.items():
            bridge.encode_record, metrics.Obstacles.clearance = encoder, clearance
            try:
                runs = [one_grade(folder) for _ in range(max(1, args.repeat))]
            finally:
                bridge.encode_record, metrics.Obstacles.clearance = binary, compiled
            wall, cpu, kids, items = min(runs, key=lambda r: r[1] + r[2])
            results[way] = (wall, cpu, kids, items)
            print(f"{way:>7s}: wall {wall:6.1f} s, grader CPU {cpu:5.1f} s, sandbox CPU {kids:5.1f} s")
    (w0, c0, k0, i0), (w1, c1, k1, i1) = results["before"], results["now"]
    print(f"now vs before: wall x{w0 / w1:.2f}, grader CPU x{c0 / c1:.2f}, sandbox CPU x{k0 / k1:.2f}, "
          f"all CPU x{(c0 + k0) / (c1 + k1):.2f}")
    if i0 != i1:
        print("the two ways gave different items", file=sys.stderr)
        return 1
    print(f"same items both ways ({len(i1)} items)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
