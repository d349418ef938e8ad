"""/tf and /tf_static on the PyPI ROS 2 install, once `practica setup ros2` has built tf2_msgs:
``practica sim --ros2`` publishes the robot's frames, a plain rclpy tf client receives them, and
Assignment 1's check expects the same topics over ROS 2 as on the built-in simulator."""

from __future__ import annotations

import json
import sys

import pytest

from .conftest import HERE

pytestmark = [pytest.mark.ros2, pytest.mark.slow]


def test_tf2_msgs_is_installed_by_practica_setup_ros2():
    from practica.setup_ros2 import tf2_msgs_importable

    assert tf2_msgs_importable(), "run `practica setup ros2` (make setup-test does) to build tf2_msgs"


def test_a_plain_rclpy_tf_client_receives_the_robots_frames(spawn):
    sim = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros2"])
    sim.wait_for_line(lambda line: "simulating mvsim_slam" in line, timeout=30)
    listener = spawn(argv=[sys.executable, str(HERE / "rclpy_tf_listener.py"), "--seconds", "30"])
    heard = json.loads(listener.wait_for_line(lambda line: line.startswith("{"), timeout=60))
    tf = {tuple(p) for p in heard["/tf"]}
    assert {("map", "odom"), ("odom", "base_link"), ("base_link", "laser1")} <= tf
    assert [["base_link", "base_footprint"]] == heard["/tf_static"]


def test_assignment1_on_ros2_expects_the_same_topics_as_on_the_simulator(ros2_context, spawn):
    ctx = ros2_context
    import practica
    from practica.checks import assignment1 as a1

    with practica.Context("sim", world="mvsim_slam", seed=0) as local:
        answers = a1.answers_from_graph(local.graph())  # the right table on the built-in simulator
    assert {"/tf", "/tf_static"} <= set(answers["topics"])
    sim = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros2"])
    sim.wait_for_line(lambda line: "simulating mvsim_slam" in line, timeout=30)
    reports = []

    def same() -> bool:
        reports.append(a1.check_answers(answers, ctx.graph()))
        return reports[-1].ok

    assert ctx.spin_until(same, 20.0), str(reports[-1])


def test_practica_setup_ros2_is_idempotent():
    import subprocess

    done = subprocess.run([sys.executable, "-m", "practica.cli", "setup", "ros2"], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "already importable; nothing to do" in done.stdout
