"""Seconds per submission and speedup of ``practica grade --gradebook`` for 1..N workers.

    .venv/bin/python bench/grade_batch.py [--submissions 8] [--max-workers N] [--dask] [--tls]

Makes a class of ``--submissions`` copies of one complete submission (the honest node of
``tests/data/submissions/honest_tuples_tf``: every check and every scenario runs, the slowest
kind of submission; each copy differs by a comment so each has its own sha256), grades it with
``grade_batch`` on 1, 2, ... ``--max-workers`` local workers (default: the number of cores) and, with ``--dask``, on a local
Dask cluster of that many single-thread workers, and prints per run: wall time, seconds per
submission, speedup over 1 worker and parallel efficiency. Every run must give the same totals.

With ``--tls`` it also grades the class on a local Dask cluster of the same size speaking the
course's mutual TLS (certificates from ``practica cluster init`` in a temporary folder, encryption
required, as ``practica cluster scheduler``/``worker`` run it), right after the plain tcp one, and
prints what TLS costs per submission, plus the two parts of it that grading time hides: a client's
connection (TLS handshakes) and one task's round trip carrying a real submission's bytes.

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

from practica.grading.batch import find_submissions, grade_batch, make_task  # noqa: E402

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


def _dask_run(subs: list[Path], book: Path, workers: int,
              course: Path | None = None) -> tuple[float, float, dict[str, str]]:
    """(wall s, CPU s, totals) of the class on a local Dask cluster: plain tcp, or with ``course``
    the course's mutual TLS (the scheduler, the workers, and the client LocalCluster itself uses
    to talk to its scheduler, each with its certificate)."""
    from distributed import LocalCluster

    from practica.grading.cluster import course_security

    kw: dict = {}
    if course is not None:
        kw = {"protocol": "tls://", "security": course_security(course, "scheduler", "worker", "client")}
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      **kw) as cluster:
        return measure(subs, book, dask=cluster.scheduler_address, cluster=course)


def _link_costs(subs: list[Path], course: Path | None, repeats: int = 20) -> tuple[float, float]:
    """(ms to connect a client, ms for one task carrying the first submission's bytes to a worker
    and its answer back) on a one-worker local cluster, plain tcp or the course's TLS."""
    from distributed import Client, LocalCluster

    from practica.grading.cluster import course_security

    task = make_task(find_submissions(subs[:1])[0], {}, {"scenarios": None, "rubric": None})
    kw: dict = {}
    client_security = None
    if course is not None:
        kw = {"protocol": "tls://", "security": course_security(course, "scheduler", "worker", "client")}
        client_security = course_security(course, "client")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None, **kw) as cluster:
        t0 = time.perf_counter()
        for _ in range(5):
            Client(cluster.scheduler_address, security=client_security, timeout="20s").close()
        connect_ms = (time.perf_counter() - t0) / 5 * 1000
        with Client(cluster.scheduler_address, security=client_security, timeout="20s") as client:
            client.submit(len, task, pure=False).result()  # warm: imports, the worker's connections
            t0 = time.perf_counter()
            for _ in range(repeats):
                client.submit(len, task, pure=False).result()
            task_ms = (time.perf_counter() - t0) / repeats * 1000
    return connect_ms, task_ms


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--submissions", type=int, default=None, help="class size (default: 4 x max workers)")
    ap.add_argument("--max-workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--dask", action="store_true", help="also on a local Dask cluster (needs practica[cluster])")
    ap.add_argument("--tls", action="store_true",
                    help="also on a local Dask cluster with the course's mutual TLS, against plain tcp (implies --dask)")
    args = ap.parse_args(argv)
    n = args.submissions or 4 * args.max_workers
    cores = os.cpu_count() or 1
    print(f"{n} complete submissions; {cores} cores on this machine")
    with tempfile.TemporaryDirectory(prefix="practica-bench-") as tmp:
        subs = make_class(Path(tmp) / "class", n)
        runs: list[tuple[str, int, float, float]] = []
        totals = None
        differ: list[str] = []  # runs whose totals differ from the first one's (reported, then exit 1)
        for w in range(1, args.max_workers + 1):
            wall, cpu, t = measure(subs, Path(tmp) / f"w{w}.csv", workers=w)
            totals = totals or t
            if t != totals:
                differ.append(f"{w} workers gave different totals: {t} vs {totals}")
            runs.append((f"{w} worker(s)", w, wall, cpu))
        links: dict[str, tuple[float, float]] = {}
        if args.dask or args.tls:
            course = None
            if args.tls:
                from practica.grading.cluster import init_course

                course = Path(tmp) / "course"
                init_course(course)
            for label, c in [("dask", None)] + ([("dask tls", course)] if args.tls else []):
                wall, cpu, t = _dask_run(subs, Path(tmp) / f"{label.replace(' ', '-')}.csv", args.max_workers, c)
                if t != totals:
                    differ.append(f"{label} gave different totals: {t} vs {totals}")
                runs.append((f"{label} x{args.max_workers}", args.max_workers, wall, cpu))
                if args.tls:
                    links[label] = _link_costs(subs, c)
            task_kb = len(make_task(find_submissions(subs[:1])[0], {}, {})["data"]) / 1024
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
    print(f"one worker: {base:.1f} s per submission{flag}; "
          + ("all runs gave the same totals" if not differ else "NOT ALL RUNS GAVE THE SAME TOTALS (below)"))
    eff = best_eff or 1.0
    class_s = 300 * base / (16 * eff)
    flag = "" if class_s <= TARGET_CLASS_S else f"  (over the {TARGET_CLASS_S / 60:.0f} min target)"
    print(f"extrapolated: 300 submissions on 16 cores = 300 x {base:.1f} s / (16 x efficiency {eff:.2f}) = "
          f"{class_s:.0f} s ({class_s / 60:.1f} min){flag}")
    idle_s = 300 * cpu1 / 16
    print(f"extrapolated from CPU time (idle cores, linear): 300 x {cpu1:.1f} s / 16 = {idle_s:.0f} s "
          f"({idle_s / 60:.1f} min)")
    if links:
        tcp = next(r for r in runs if r[0].startswith("dask x"))
        tls = next(r for r in runs if r[0].startswith("dask tls"))
        cost = (tls[2] - tcp[2]) / n
        print(f"TLS cost per submission (same class, same cluster size, same run): {tls[2] / n:.2f} s with TLS vs "
              f"{tcp[2] / n:.2f} s plain tcp = {cost * 1000:+.0f} ms ({tls[2] / tcp[2]:.3f}x); grading dominates, "
              "so this difference is mostly the machine's noise")
        (c_tcp, t_tcp), (c_tls, t_tls) = links["dask"], links["dask tls"]
        print(f"  a client's connection: {c_tls:.1f} ms with TLS vs {c_tcp:.1f} ms tcp ({c_tls / c_tcp:.2f}x); one "
              f"task carrying a {task_kb:.0f} kB submission there and back: {t_tls:.1f} ms vs {t_tcp:.1f} ms "
              f"({t_tls / t_tcp:.2f}x, {t_tls - t_tcp:+.1f} ms per submission)")
    if cores < args.max_workers:
        print(f"note: {args.max_workers} workers on {cores} cores: efficiency is bounded by the cores")
    for d in differ:  # a loaded machine can push a run past the grader's wall budgets: "too slow" items
        print(f"FAIL: {d}")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
