"""Seconds per submission and speedup of ``practica grade --gradebook`` for 1..N workers.

    .venv/bin/python bench/grade_batch.py [--submissions 8] [--max-workers N] [--dask]

Makes a class of ``--submissions`` copies of one complete submission (the honest node of
``tests/data/submissions/honest_tuples_tf``: every check and every scenario runs, the slowest
kind of submission; each copy differs by a comment so each has its own sha256), grades it with
``grade_batch`` on 1, 2, ... ``--max-workers`` local workers (default: the number of cores) and, with ``--dask``, on a local
Dask cluster of that many single-thread workers, and prints per run: wall time, seconds per
submission, speedup over 1 worker and parallel efficiency. Every run must give the same totals.

Then it extrapolates, from the measured figures, what 300 submissions cost on 16 cores: the
1-worker seconds per submission divided by 16 and by the best measured efficiency (a machine
with more cores than measured is assumed no better than the best efficiency seen here).
Targets: at most 20 s per submission with one worker on a 2-core machine, near-linear speedup,
300 submissions on 16 cores in under 10 minutes.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from practica.grading.batch import grade_batch  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
#: a complete honest node (the library's own pieces earn nothing, and would make the bench fast)
HONEST = ROOT / "tests" / "data" / "submissions" / "honest_tuples_tf" / "assignment3" / "potential_fields_nav.py"
TARGET_S_PER_SUBMISSION = 20.0
TARGET_CLASS_S = 600.0


def make_class(folder: Path, n: int) -> list[Path]:
    subs = []
    for i in range(n):
        dest = folder / f"student{i:03d}" / "assignments"
        shutil.copytree(ROOT / "assignments", dest, ignore=shutil.ignore_patterns("__pycache__"))
        (dest / "assignment3" / "potential_fields_nav.py").write_text(HONEST.read_text() + f"# copy {i}\n")
        subs.append(dest)
    return subs


def _cpu() -> float:
    """CPU seconds (user + system) of this process and of every child it has reaped."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def measure(subs: list[Path], book: Path, **kw) -> tuple[float, float, dict[str, str]]:
    """(wall s, CPU s, totals by submission) of one batch (the pool's workers are reaped at its end,
    so their CPU time and their sandbox children's is counted)."""
    t0, c0 = time.perf_counter(), _cpu()
    # a fixed key of its own: the bench never creates the instructor's ~/.config/practica/course.key
    res = grade_batch(subs, book, progress=False, course_key=b"bench course key" * 2, **kw)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    if res.errors:
        raise SystemExit(f"grading failed: {res.errors}")
    return wall, cpu, {r["submission"]: str(r["total"]) for r in res.rows}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--submissions", type=int, default=None, help="class size (default: 4 x max workers)")
    ap.add_argument("--max-workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--dask", action="store_true", help="also on a local Dask cluster (needs practica[cluster])")
    args = ap.parse_args(argv)
    n = args.submissions or 4 * args.max_workers
    cores = os.cpu_count() or 1
    print(f"{n} complete submissions; {cores} cores on this machine")
    with tempfile.TemporaryDirectory(prefix="practica-bench-") as tmp:
        subs = make_class(Path(tmp) / "class", n)
        runs: list[tuple[str, int, float, float]] = []
        totals = None
        for w in range(1, args.max_workers + 1):
            wall, cpu, t = measure(subs, Path(tmp) / f"w{w}.csv", workers=w)
            totals = totals or t
            if t != totals:
                raise SystemExit(f"{w} workers gave different totals: {t} vs {totals}")
            runs.append((f"{w} worker(s)", w, wall, cpu))
        if args.dask:
            from distributed import LocalCluster

            with LocalCluster(n_workers=args.max_workers, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                wall, cpu, t = measure(subs, Path(tmp) / "dask.csv", dask=cluster.scheduler_address)
            if t != totals:
                raise SystemExit(f"Dask gave different totals: {t} vs {totals}")
            runs.append((f"dask x{args.max_workers}", args.max_workers, wall, cpu))
    base = runs[0][2] / n
    load = os.getloadavg()[0]
    print(f"{'run':<14} {'wall [s]':>9} {'s/submission':>13} {'CPU s/subm.':>12} {'speedup':>8} {'efficiency':>10}")
    best_eff = 0.0
    for label, w, wall, cpu in runs:
        per = wall / n
        speedup = base / per
        eff = speedup / w
        if w > 1 and not label.startswith("dask"):
            best_eff = max(best_eff, eff)
        # a Dask cluster's worker processes are not this process's reaped children: no CPU figure
        cpu_txt = "-" if label.startswith("dask") else f"{cpu / n:.2f}"
        print(f"{label:<14} {wall:9.1f} {per:13.2f} {cpu_txt:>12} {speedup:8.2f} {eff:10.2f}")
    cpu1 = runs[0][3] / n
    print(f"load average at the end: {load:.1f} on {cores} cores (other work on the machine slows the wall "
          f"times; CPU s per submission is what one idle core would take, {cpu1:.1f} s)")
    flag = "" if base <= TARGET_S_PER_SUBMISSION else f"  (over the {TARGET_S_PER_SUBMISSION:.0f} s target)"
    print(f"one worker: {base:.1f} s per submission{flag}; all runs gave the same totals")
    eff = best_eff or 1.0
    class_s = 300 * base / (16 * eff)
    flag = "" if class_s <= TARGET_CLASS_S else f"  (over the {TARGET_CLASS_S / 60:.0f} min target)"
    print(f"extrapolated: 300 submissions on 16 cores = 300 x {base:.1f} s / (16 x efficiency {eff:.2f}) = "
          f"{class_s:.0f} s ({class_s / 60:.1f} min){flag}")
    idle_s = 300 * cpu1 / 16
    print(f"extrapolated from CPU time (idle cores, linear): 300 x {cpu1:.1f} s / 16 = {idle_s:.0f} s "
          f"({idle_s / 60:.1f} min)")
    if cores < args.max_workers:
        print(f"note: {args.max_workers} workers on {cores} cores: efficiency is bounded by the cores")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
