"""In the ROS 1 environment rclpy is absent (the two can't share an interpreter): asking for the
ros2 backend must say how to install it, in one clear error, from the API and from the CLI."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

import practica
from practica.node.errors import BackendUnavailableError

pytestmark = pytest.mark.skipif(importlib.util.find_spec("rclpy") is not None,
                                reason="rclpy is importable here; this checks the environment without it")


def test_connect_ros2_without_rclpy_names_the_install_commands():
    with pytest.raises(BackendUnavailableError) as info:
        practica.connect("ros2")
    text = str(info.value)
    assert "pip install -e '.[ros2]'" in text and "ros-jazzy-rclpy" in text
    assert "source /opt/ros/" in text


def test_cli_ros2_without_rclpy_prints_one_line_and_exits_2():
    out = subprocess.run([sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros2"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr and "pip install" in out.stderr
