"""``practica sim WORLD --ros2`` publishes a world file's IMU on ``/imu`` as sensor_msgs/Imu,
read by a plain rclpy program (no practica imports)."""

from __future__ import annotations

import json
import sys

import pytest

from ..conftest import DATA_DIR

pytestmark = [pytest.mark.ros2, pytest.mark.slow]

IMU_WORLD = DATA_DIR / "worlds" / "imu_robot.world.xml"

RCLPY_IMU_LISTENER = """
import json, rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu
rclpy.init()
node = rclpy.create_node("imu_listener")
got = []
node.create_subscription(Imu, "/imu", got.append, qos_profile_sensor_data)
while len(got) < 20:
    rclpy.spin_once(node, timeout_sec=1.0)
m = got[-1]
print(json.dumps({"n": len(got), "frame": m.header.frame_id, "az": m.linear_acceleration.z,
                  "wz": m.angular_velocity.z, "ori_cov0": m.orientation_covariance[0],
                  "gyro_cov0": m.angular_velocity_covariance[0]}), flush=True)
"""


def test_practica_sim_publishes_the_world_files_imu_to_plain_rclpy(spawn):
    sim = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", str(IMU_WORLD), "--ros2"])
    sim.wait_for_line(lambda line: "simulating" in line, timeout=30)
    listener = spawn(argv=[sys.executable, "-c", RCLPY_IMU_LISTENER])
    got = json.loads(listener.wait_for_line(lambda line: line.startswith("{"), timeout=30))
    assert got["n"] >= 20 and got["frame"] == "imu"
    assert got["az"] == pytest.approx(9.81, abs=0.2)  # at rest: gravity's reaction, REP 145
    assert abs(got["wz"]) < 0.01
    assert got["ori_cov0"] == -1.0  # imu.sensor.xml: measure_orientation false
    assert got["gyro_cov0"] == pytest.approx(0.001 ** 2)
