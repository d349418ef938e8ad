"""``practica sim WORLD --ros1`` publishes a world file's IMU on ``/imu`` as sensor_msgs/Imu,
read by a plain rospy program (no practica imports)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

from practica.node.errors import BackendUnavailableError

from ..conftest import DATA_DIR

try:
    import practica.backends.ros1  # noqa: F401
except BackendUnavailableError as exc:  # e.g. collected by the main .venv, which has rclpy
    pytest.skip(str(exc), allow_module_level=True)

pytestmark = [pytest.mark.ros1, pytest.mark.slow]

IMU_WORLD = DATA_DIR / "worlds" / "imu_robot.world.xml"

ROSPY_IMU_LISTENER = """
import json, rospy
from sensor_msgs.msg import Imu
rospy.init_node("imu_listener", disable_signals=True)
m = None
for _ in range(20):
    m = rospy.wait_for_message("/imu", Imu, timeout=30)
print(json.dumps({"frame": m.header.frame_id, "az": m.linear_acceleration.z,
                  "ori_cov0": m.orientation_covariance[0]}), flush=True)
"""


def test_practica_sim_publishes_the_world_files_imu_to_plain_rospy(ros_master):
    sim = subprocess.Popen([sys.executable, "-m", "practica.cli", "sim", str(IMU_WORLD), "--ros1"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=dict(os.environ), start_new_session=True)
    try:
        assert "simulating" in sim.stdout.readline(), sim.stderr.read()[-3000:]
        out = subprocess.run([sys.executable, "-c", ROSPY_IMU_LISTENER], capture_output=True,
                             text=True, timeout=120, env=dict(os.environ))
        assert out.returncode == 0, out.stderr[-3000:]
        got = json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        os.killpg(sim.pid, signal.SIGINT)
        try:
            sim.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(sim.pid, signal.SIGKILL)
            sim.wait(5)
    assert got["frame"] == "imu"
    assert got["az"] == pytest.approx(9.81, abs=0.2)
    assert got["ori_cov0"] == -1.0
