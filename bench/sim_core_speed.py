"""Real-time factor of the simulator core (physics + vehicles + lasers) on MVSim tutorial worlds.

Usage: python bench/sim_core_speed.py [world-name ...] [--seconds S]
Prints, per world, sim seconds per wall second and microseconds per physics step.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

from practica.sim.loader import load_world
from practica.sim.simulator import Simulator

WORLDS = Path(__file__).resolve().parents[1] / "practica" / "worlds" / "mvsim" / "mvsim_tutorial"


def measure(name: str, seconds: float) -> tuple[float, float, int]:
    """(real-time factor, us per step, scans) for ``seconds`` of sim time, robots driving."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        world = load_world(WORLDS / f"{name}.world.xml")
    sim = Simulator(world, seed=1)
    for i, v in enumerate(sim.vehicles.values()):
        v.set_twist(0.5, 0.2 if i % 2 else -0.2)
    sim.run(0.2)  # warm-up (numba compile / cache load)
    steps = int(round(seconds / sim.dt))
    scans = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        scans += len(sim.step())
    wall = time.perf_counter() - t0
    return steps * sim.dt / wall, 1e6 * wall / steps, scans


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("worlds", nargs="*", default=["mvsim_slam", "demo_many_robots"])
    ap.add_argument("--seconds", type=float, default=20.0)
    args = ap.parse_args()
    for name in args.worlds:
        rtf, us, scans = measure(name, args.seconds)
        print(f"{name:24s} {rtf:8.1f}x real time  {us:8.1f} us/step  {scans} scans")


if __name__ == "__main__":
    main()
