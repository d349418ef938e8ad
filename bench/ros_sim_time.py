"""How fast ROS time runs for a ``use_sim_time`` rclpy node against ``practica sim --ros2
--realtime-factor K`` (the simulator publishes /clock; the node is another process).

    python bench/ros_sim_time.py                    # K = 1, 3, 10; 4 wall seconds each
    python bench/ros_sim_time.py --factors 3 --seconds 10

Prints, per factor, the node's simulated seconds per wall second and its ratio to K (1.00 =
exact; a loaded machine lags, the simulator never sprints to catch up), and the largest
|stamp - clock| of the ground truth the node received. Needs the ros2 extra. Runs on a private
loopback domain. tests/ros2/test_sim_time.py checks the behaviour, this the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBE = ROOT / "tests" / "ros2" / "rclpy_clock_probe.py"


def measure(factor: float, seconds: float) -> dict:
    env = {**os.environ, "ROS_DOMAIN_ID": str(150 + os.getpid() % 50),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"}
    sim = subprocess.Popen([sys.executable, "-m", "practica.cli", "sim", "demo_1robot", "--ros2",
                            "--realtime-factor", str(factor)], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    try:
        sim.stdout.readline()  # "practica: simulating ..."
        out = subprocess.run([sys.executable, str(PROBE), str(seconds), "--ros-args", "-p",
                              "use_sim_time:=true"], env=env, capture_output=True, text=True,
                             timeout=120 + seconds)
        return json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        sim.terminate()
        sim.wait(20)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--factors", type=float, nargs="+", default=[1.0, 3.0, 10.0])
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}; {args.seconds:g} wall s per factor")
    print(f"{'K':>5} {'sim s / wall s':>15} {'/ K':>6} {'max |stamp-clock| s':>20}")
    for k in args.factors:
        out = measure(k, args.seconds)
        rate = (out["sim"][1] - out["sim"][0]) / (out["wall"][1] - out["wall"][0])
        lag = max((abs(x) for x in out["stamp_minus_clock"]), default=float("nan"))
        print(f"{k:>5g} {rate:>15.3f} {rate / k:>6.3f} {lag:>20.3f}")


if __name__ == "__main__":
    main()
