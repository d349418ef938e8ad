"""How long each hostile world takes to be refused, and how far the bundled worlds are from the limits.

Run from the repository root::

    .venv/bin/python bench/hostile_worlds.py [--repeat 3] [--only billion_laughs huge_nrays]

For every case of tests/hostile_world_cases.py (entity bombs, huge sizes, include/loop/substitution
blowups, huge expressions, bad values in included files) it prints the wall time of
``load_world`` until its WorldFileError (best of ``--repeat`` runs), the peak of Python-traced
memory (one extra run under tracemalloc), whether the error is the expected one, and the time as
a multiple of loading the largest bundled world (demo_greenhouse), measured in the same run. The
target is under 1 s for every case. Then, for each per-load limit of
practica/sim/loader/limits.py, the most any bundled world uses and the margin to the limit.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import sys
import tempfile
import time
import tracemalloc
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from hostile_world_cases import CASES, HostileCase  # noqa: E402

from practica.sim import WorldFileError, load_world  # noqa: E402
from practica.sim.loader import limits  # noqa: E402
from practica.worlds import list_worlds  # noqa: E402

TARGET_S = 1.0
BASELINE_WORLD = "demo_greenhouse"


def _load(path: Path | str) -> WorldFileError | None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            load_world(path)
        except WorldFileError as exc:
            return exc
    return None


def _best_time(path: Path | str, repeat: int) -> tuple[float, WorldFileError | None]:
    best, error = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        error = _load(path)
        best = min(best, time.perf_counter() - t0)
    return best, error


def _peak_bytes(path: Path) -> int:
    tracemalloc.start()
    try:
        _load(path)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _verdict(case: HostileCase, error: WorldFileError | None) -> str:
    if error is None:
        return "LOADED (expected an error)"
    text = str(error)
    if Path(error.file).name != case.file or not re.search(case.message, text):
        return f"UNEXPECTED: {text[:160]}"
    return "ok" if "\n" not in text else "MULTI-LINE"


def bench_cases(names: list[str], repeat: int) -> int:
    _load(BASELINE_WORLD)  # warm imports and caches
    baseline, _ = _best_time(BASELINE_WORLD, repeat)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"baseline: {BASELINE_WORLD} loads in {baseline * 1e3:.1f} ms (best of {repeat}); "
        f"machine load average {load:.1f} on {os.cpu_count()} cores\n"
    )
    print(f"{'case':32s} {'refused in':>11s} {'x baseline':>10s} {'peak MB':>8s}  verdict")
    worst, failures = 0.0, 0
    for case in CASES:
        if names and case.name not in names:
            continue
        with tempfile.TemporaryDirectory() as folder:
            path = case.build(Path(folder))
            seconds, error = _best_time(path, repeat)
            peak = _peak_bytes(path)
        verdict = _verdict(case, error)
        slow = seconds >= TARGET_S
        failures += verdict != "ok" or slow
        worst = max(worst, seconds)
        flag = "  SLOWER THAN 1 s" if slow else ""
        print(
            f"{case.name:32s} {seconds * 1e3:9.1f} ms {seconds / baseline:10.1f} "
            f"{peak / 1e6:8.1f}  {verdict}{flag}"
        )
    print(f"\nslowest refusal: {worst * 1e3:.1f} ms (target < {TARGET_S * 1e3:.0f} ms)")
    return failures


def bundled_margins() -> None:
    """Peak per-load usage over the bundled worlds, recorded by wrapping Budget.charge."""
    peak: collections.Counter[str] = collections.Counter()
    where: dict[str, str] = {}
    original = limits.Budget.charge
    current = [""]

    def recording(self: limits.Budget, kind: str, amount: int = 1) -> None:
        original(self, kind, amount)
        if self.used[kind] > peak[kind]:
            peak[kind], where[kind] = self.used[kind], current[0]

    limits.Budget.charge = recording  # type: ignore[method-assign]
    try:
        for name in list_worlds():
            current[0] = name
            _load(name)
    finally:
        limits.Budget.charge = original  # type: ignore[method-assign]
    print(f"\n{'per-load limit':24s} {'bundled peak':>13s} {'limit':>12s} {'margin':>8s}  (world)")
    for kind, (limit, _what) in limits.LOAD_LIMITS.items():
        used = peak[kind]
        margin = f"{limit / used:7.0f}x" if used else "    n/a"
        print(f"{kind:24s} {used:13d} {limit:12d} {margin}  ({where.get(kind, '-')})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per case (best kept)")
    parser.add_argument("--only", nargs="*", default=[], help="case names to run")
    args = parser.parse_args()
    failures = bench_cases(args.only, max(1, args.repeat))
    bundled_margins()
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
