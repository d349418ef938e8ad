"""Compile the simulator's numba kernels once, ahead of the first run: ``python -m practica.sim.warmup``.

The physics, controllers, odometry and laser kernels are compiled by numba on first use and
cached next to their modules (``cache=True``). On a fresh checkout that first use costs about
10 s, and it would land inside whatever ran first: a notebook's ``topic_echo`` with a 10 s wall
bound, a student's first teleop press, a grader's first drive. ``make setup`` (and the ROS 1
venv's setup) run this module right after installing, so the cost is paid while installing.

Running it again is cheap (the cache is loaded, nothing recompiles). A failure here is not fatal:
the kernels then compile on first use, as they would without it.
"""

from __future__ import annotations

import math
import sys
import time

from practica.sim.loader import load_world
from practica.sim.sample_worlds import (
    BlockSpec,
    LaserSpec,
    Pose2D,
    WallSegment,
    car,
    small_robot,
    world,
)
from practica.sim.simulator import Simulator
from practica.worlds import resolve_world


def warm_up() -> float:
    """Run a few tiny worlds that reach every compiled kernel; returns the seconds spent.

    Each kernel is compiled for the argument types real runs give it, so the worlds are real
    worlds: a differential robot on an occupancy grid (mvsim_slam), an Ackermann car with two
    lasers on a gridmap (demo_1robot), and hand-built walls and blocks (polygon segments).
    """
    started = time.perf_counter()
    laser = LaserSpec(name="laser1", pose=Pose2D(0.2, 0.0, 0.0), nrays=91, fov=math.pi, max_range=10.0)
    specs = [
        load_world(resolve_world("mvsim_slam"), seed=0),
        load_world(resolve_world("demo_1robot"), seed=0),
        world(small_robot(x=-6.0, lasers=[laser]), car(ctrl="twist_front_steer_pid"),
              walls=[WallSegment(8.0, -5.0, 8.0, 5.0)],
              blocks=[BlockSpec("box", Pose2D(-4.0, 0.0, 0.0),
                                [(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)])]),
    ]
    for spec in specs:
        sim = Simulator(spec, seed=0)
        for vehicle in sim.vehicles.values():
            vehicle.set_twist(0.3, 0.1)  # within every bundled car's steering limit
        sim.run(0.3)
    return time.perf_counter() - started


def main() -> int:
    try:
        seconds = warm_up()
    except Exception as exc:  # noqa: BLE001 - warming up is an optimisation, never a failure
        print(f"practica: could not pre-compile the simulator ({type(exc).__name__}: {exc}); "
              "it will compile on first use instead", file=sys.stderr)
        return 0
    print(f"practica: simulator kernels compiled and cached ({seconds:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
