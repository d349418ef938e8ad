"""ir-sim's cost per step in the world of ``raycast_speed.py``: run with ir-sim's own interpreter.

ir-sim (PyPI ``ir-sim``) is *not* a practica dependency; install it in a side venv::

    python3 -m venv /tmp/irsim-venv && /tmp/irsim-venv/bin/pip install ir-sim
    /tmp/irsim-venv/bin/python bench/irsim_obstacles.py --obstacles '[[3.1, 4.2], ...]'

The world: a 20 m x 20 m room (its walls as one closed linestring obstacle), ``--obstacles``
circles of radius 0.3 m, one static differential robot at the centre carrying a 360-degree lidar of
``--beams`` beams and ``--range`` metres, no display. Prints one JSON object: the median wall time
of ``env.step()`` and, separately, of the lidar update alone, in milliseconds, and the mean CPU
time of ``env.step()`` (``step_cpu_ms``, this process only: what bench/sim_speed.py compares).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time

os.environ.setdefault("MPLBACKEND", "Agg")


def world_yaml(obstacles: list[list[float]], beams: int, max_range: float, radius: float,
               step_time: float = 0.05) -> str:
    obst_states = ", ".join(f"[{x:.6f}, {y:.6f}, 0]" for x, y in obstacles)
    return f"""
world:
  height: 20
  width: 20
  step_time: {step_time}
  sample_time: {step_time}
  offset: [0, 0]
  collision_mode: 'unobstructed'

robot:
  - kinematics: {{name: 'diff'}}
    shape: {{name: 'circle', radius: 0.2}}
    state: [10, 10, 0]
    goal: [10, 10, 0]
    sensors:
      - name: 'lidar2d'
        range_min: 0.02
        range_max: {max_range}
        angle_range: {2 * math.pi}
        number: {beams}
        noise: False

obstacle:
  - number: {len(obstacles)}
    distribution: {{name: 'manual'}}
    shape: [{{name: 'circle', radius: {radius}}}]
    state: [{obst_states}]
  - shape: {{name: 'linestring', vertices: [[0, 0], [20, 0], [20, 20], [0, 20], [0, 0]]}}
    state: [0, 0, 0]
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--obstacles", required=True, help="JSON list of [x, y] circle centres (m)")
    ap.add_argument("--beams", type=int, default=360)
    ap.add_argument("--range", type=float, default=10.0, dest="max_range")
    ap.add_argument("--radius", type=float, default=0.3)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--step-time", type=float, default=0.05, help="ir-sim step_time (s)")
    args = ap.parse_args()

    import irsim  # noqa: PLC0415 - only available in the side venv

    obstacles = json.loads(args.obstacles)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "practica_bench.yaml")
        with open(path, "w") as f:
            f.write(world_yaml(obstacles, args.beams, args.max_range, args.radius, args.step_time))
        env = irsim.make(path, display=False, disable_all_plot=True)

    robot = env.robot_list[0]
    lidar = robot.lidar
    step_ms: list[float] = []
    lidar_ms: list[float] = []
    cpu = 0.0
    for k in range(args.steps + 10):
        c0 = time.process_time()
        t0 = time.perf_counter()
        env.step([0.0, 0.0])
        t1 = time.perf_counter()
        c1 = time.process_time()
        lidar.step(robot.state)
        t2 = time.perf_counter()
        if k >= 10:  # warm-up
            step_ms.append(1e3 * (t1 - t0))
            lidar_ms.append(1e3 * (t2 - t1))
            cpu += c1 - c0
    ranges = lidar.get_scan()["ranges"]
    print(json.dumps({
        "irsim_version": getattr(irsim, "__version__", "unknown"),
        "python": sys.version.split()[0],
        "beams": args.beams,
        "obstacles": len(obstacles),
        "max_range_m": args.max_range,
        "steps": args.steps,
        "step_time_s": args.step_time,
        "step_ms_median": statistics.median(step_ms),
        "step_cpu_ms": 1e3 * cpu / args.steps,
        "lidar_ms_median": statistics.median(lidar_ms),
        "hits": int(sum(1 for r in ranges if r < args.max_range)),
    }))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
