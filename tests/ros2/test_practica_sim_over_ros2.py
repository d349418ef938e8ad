"""The key cross-process check: ``practica sim mvsim_slam --ros2`` stands in for mvsim_node, and
a plain rclpy program (no practica imports) drives it the way the lab's reactive_nav does."""

from __future__ import annotations

import json
import math
import sys

import pytest

from .conftest import HERE

pytestmark = [pytest.mark.ros2, pytest.mark.slow]


def test_plain_rclpy_client_drives_practica_sim_and_the_watchdog_stops_it(spawn):
    sim = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros2"])
    sim.wait_for_line(lambda line: "simulating mvsim_slam" in line, timeout=30)
    driver = spawn(argv=[sys.executable, str(HERE / "rclpy_mvsim_driver.py"), "2.0", "0.5", "0.0"])
    phases = {}
    for phase in ("start", "driven", "stopped", "still"):
        line = driver.wait_for_line(lambda line, p=phase: f'"phase": "{p}"' in line, timeout=30)
        phases[phase] = json.loads(line)
    start, driven, stopped, still = (phases[p]["pose"] for p in ("start", "driven", "stopped", "still"))
    assert phases["start"]["scan"] == [181, "laser1", 30.0]  # lidar2d.sensor.xml: 181 rays, 30 m
    assert start[5] == "odom"
    moved = math.hypot(driven[0] - start[0], driven[1] - start[1])
    assert 0.5 < moved < 1.3, moved  # 0.5 m/s for 2 s, minus the PID's spin-up
    assert driven[4] > 0.3  # ground truth twist: moving forward in base_link
    # the last command holds for MVSim's 1 s watchdog, then it is zeroed and the robot stops
    assert math.hypot(stopped[0] - driven[0], stopped[1] - driven[1]) > 0.3
    coast = math.hypot(still[0] - stopped[0], still[1] - stopped[1])
    assert coast < 0.01, json.dumps(phases)
    assert abs(still[4]) < 0.02
    assert phases["still"]["scans"] - phases["start"]["scans"] > 60  # ~20 Hz for ~6 s


def test_a_second_simulator_on_the_same_domain_is_detected_and_refused(spawn):
    first = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros2"])
    first.wait_for_line(lambda line: "simulating mvsim_slam" in line, timeout=30)
    second = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros2"])
    assert second.proc.wait(timeout=60) == 2
    err = second.proc.stderr.read()
    assert "already running" in err and "/mvsim" in err and "ROS_DOMAIN_ID" in err
    assert "Traceback" not in err
    assert first.proc.poll() is None  # the first one is untouched
