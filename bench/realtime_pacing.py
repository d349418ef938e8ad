"""How closely the simulator bus follows the wall clock when paced (``ctx.start(realtime_factor=K)``).

    python bench/realtime_pacing.py                 # K = 0.5, 1, 2, 4 for 2 wall seconds each
    python bench/realtime_pacing.py --seconds 5 --factors 1 10

Prints, per factor, simulated seconds per wall second measured over the run, and the ratio to
the factor asked for (1.00 = exact). Tests check the pacing arithmetic on a fake clock
(tests/test_node_api.py); this is the real clock on this machine, under its current load.
"""

from __future__ import annotations

import argparse
import os
import time

import practica


def measure(factor: float, seconds: float) -> float:
    """Simulated seconds per wall second with a 100 Hz timer, paced at ``factor``."""
    with practica.Context("sim") as ctx:
        ctx.create_node("bg").create_timer(0.01, lambda: None)
        ctx.start(realtime_factor=factor)
        t0, s0 = time.perf_counter(), ctx.now()
        time.sleep(seconds)
        rate = (ctx.now() - s0) / (time.perf_counter() - t0)
        ctx.stop()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--factors", type=float, nargs="+", default=[0.5, 1.0, 2.0, 4.0])
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}; {args.seconds:g} wall s per factor")
    print(f"{'factor':>7} {'sim s / wall s':>15} {'/ factor':>9}")
    for k in args.factors:
        rate = measure(k, args.seconds)
        print(f"{k:>7g} {rate:>15.3f} {rate / k:>9.3f}")


if __name__ == "__main__":
    main()
