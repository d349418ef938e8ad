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


def test_practica_api_controller_runs_unchanged_on_ros2_against_the_simulator_process(ros2_context, spawn):
    """The reverse direction: code written on the practica API (the textbook controller, exactly
    what the sim-backend tests run) drives ``practica sim --ros2`` in another process. The client
    starts first and connects when the simulator appears; killing the simulator mid-run leaves it
    timing out cleanly."""
    import signal
    import time

    from practica import msgs as M
    from practica_instructor import naive

    nav_node = ros2_context.create_node("potential_fields_nav")
    controller = naive.create_controller(nav_node, params={"sensor_pose": (0.5, 0.0, 0.0)})
    poses: list[M.Odometry] = []
    watcher = ros2_context.create_node("watcher")
    watcher.create_subscription(M.Odometry, "/base_pose_ground_truth", poses.append, 10)
    goal_pub = watcher.create_publisher(M.PoseStamped, "/goal_pose", 10)
    assert not ros2_context.spin_until(lambda: poses, 0.5)  # no simulator yet

    sim = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros2"])
    sim.wait_for_line(lambda line: "simulating mvsim_slam" in line, timeout=30)
    assert ros2_context.spin_until(lambda: poses and goal_pub.get_subscription_count() > 0, 15.0)
    goal = M.PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x, goal.pose.position.y = 26.0, 22.0  # 4 m ahead of r1 at (22, 22)

    def distance() -> float:
        p = poses[-1].pose.pose.position
        return math.hypot(p.x - 26.0, p.y - 22.0)

    deadline = time.monotonic() + 40.0
    while time.monotonic() < deadline and not controller.reached:
        goal_pub.publish(goal)  # re-sent, like RViz users do, until the controller has it
        ros2_context.spin_until(lambda: controller.reached, 1.0)
    assert controller.reached and distance() < 0.5, distance()

    sim.proc.send_signal(signal.SIGKILL)
    sim.proc.wait(timeout=10)
    ros2_context.spin_for(0.5)
    n = len(poses)
    t0 = ros2_context.now()
    assert not ros2_context.spin_until(lambda: len(poses) > n, 1.0)  # no more data (a hang: the timeout)
    assert ros2_context.now() - t0 >= 1.0
