"""Wall time of the whole navigation suite per controller, and who succeeds where.

    .venv/bin/python bench/nav_suite.py [--controllers naive improved] [--seeds 0]

Runs every bundled scenario (practica/scenarios) with each controller on the built-in simulator
(as fast as the CPU allows), prints one table row per scenario (outcome, time, path ratio, omega
sign changes for each controller) and the suite's wall time per controller. Target: under 60 s
for ``improved`` on a 2-core machine. ``--seeds`` overrides every scenario's seed (sensor noise
and random worlds) to check that outcomes do not hinge on one draw.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from practica.nav.cli import controller_name  # noqa: E402
from practica.nav.runner import run_scenario  # noqa: E402
from practica.nav.scenario import bundled_scenarios, load_scenario  # noqa: E402

TARGET_S = 60.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", nargs="+", default=["naive", "improved"])
    ap.add_argument("--seeds", nargs="+", type=int, default=None,
                    help="override every scenario's seed (default: each scenario's own)")
    args = ap.parse_args(argv)
    logging.getLogger("practica.node.potential_fields_nav").setLevel(logging.WARNING)
    scenarios = [load_scenario(p) for p in bundled_scenarios()]
    seeds = args.seeds or [None]
    results: dict[tuple[str, str, int | None], object] = {}
    walls: dict[tuple[str, int | None], float] = {}
    for seed in seeds:
        for ctrl in args.controllers:
            t0 = time.perf_counter()
            for sc in scenarios:
                run = sc if seed is None else dataclasses.replace(sc, seed=seed)
                results[(ctrl, sc.name, seed)] = run_scenario(controller_name(ctrl), run)
                print(".", end="", file=sys.stderr, flush=True)
            walls[(ctrl, seed)] = time.perf_counter() - t0
        print(file=sys.stderr)

    for seed in seeds:
        if seed is not None:
            print(f"\nseed {seed}")
        cols = "".join(f" | {c:<8} {'t[s]':>6} {'ratio':>5} {'osc':>4}" for c in args.controllers)
        head = f"{'scenario':<18}{cols}"
        print(head)
        print("-" * len(head))
        for sc in scenarios:
            row = f"{sc.name:<18}"
            for c in args.controllers:
                r = results[(c, sc.name, seed)]
                row += f" | {r.outcome:<8} {r.time:6.1f} {r.path_ratio:5.2f} {r.omega_sign_changes:4d}"
            print(row)
        for c in args.controllers:
            ok = sum(results[(c, sc.name, seed)].outcome == "success" for sc in scenarios)
            wall = walls[(c, seed)]
            sim = sum(results[(c, sc.name, seed)].time for sc in scenarios)
            flag = "" if c != "improved" or wall < TARGET_S else f"  (over the {TARGET_S:.0f} s target)"
            print(f"{c:<9} {ok}/{len(scenarios)} succeeded; suite wall time {wall:5.1f} s for {sim:6.1f} s "
                  f"simulated ({sim / wall:4.1f}x real time){flag}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
