"""Recording over ROS 1: ``practica sim --ros1 --record`` and ``ctx.record`` on the ros1
backend write rosbag2 MCAP files (ROS 2 CDR, ROS 2 schemas: one file format for every backend)
that mcap-ros2-support and rosbags read back."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from practica.node.errors import BackendUnavailableError

try:
    import practica.backends.ros1  # noqa: F401
except BackendUnavailableError as exc:  # e.g. collected by the main .venv, which has rclpy
    pytest.skip(str(exc), allow_module_level=True)

pytest.importorskip("rosbags", reason="the record extra is not installed")
read_ros2_messages = pytest.importorskip("mcap_ros2.reader").read_ros2_messages
from rosbags.rosbag2 import Reader  # noqa: E402

pytestmark = [pytest.mark.ros1, pytest.mark.slow]


def _by_topic(path):
    out: dict[str, list] = {}
    for m in read_ros2_messages(str(path)):
        out.setdefault(m.channel.topic, []).append(m)
    return out


def test_simulator_and_client_recordings_over_ros1(ros1_context, tmp_path):
    from practica import msgs as M

    sim_bag, client_bag = tmp_path / "sim.mcap", tmp_path / "client.mcap"
    sim = subprocess.Popen([sys.executable, "-m", "practica.cli", "sim", "demo_1robot", "--ros1",
                            "--record", str(sim_bag), "--record-topics", "/cmd_vel", "/odom", "/laser1",
                            "/clock"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=dict(os.environ), start_new_session=True)
    try:
        line = sim.stdout.readline()
        assert "simulating demo_1robot as node /mvsim on ros1" in line, sim.stderr.read()[-3000:]
        node = ros1_context.create_node("driver")
        cmd = node.create_publisher(M.Twist, "/cmd_vel", 10)
        recorder = ros1_context.record(client_bag, topics=["/base_pose_ground_truth", "/laser1"])
        assert ros1_context.spin_until(lambda: recorder.message_counts["/base_pose_ground_truth"] > 0, 15.0)
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            cmd.publish(M.Twist(linear=M.Vector3(x=0.5)))
            ros1_context.spin_for(0.1)
        recorder.stop()
    finally:
        os.killpg(sim.pid, signal.SIGINT)  # Ctrl-C: the CLI finishes the bag and exits
        try:
            out, err = sim.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(sim.pid, signal.SIGKILL)  # never leave a /mvsim behind for the next tests
            sim.communicate()
            raise
    assert sim.returncode == 0, err[-3000:]
    assert "recorded" in out

    sim_topics = _by_topic(sim_bag)
    assert set(sim_topics) == {"/cmd_vel", "/odom", "/laser1", "/clock"}
    assert len(sim_topics["/cmd_vel"]) >= 10 and sim_topics["/cmd_vel"][0].ros_msg.linear.x == 0.5
    assert sim_topics["/laser1"][0].schema.name == "sensor_msgs/msg/LaserScan"
    client_topics = _by_topic(client_bag)
    gt = client_topics["/base_pose_ground_truth"]
    assert len(gt) > 50
    stamps = [m.ros_msg.header.stamp.sec * 10**9 + m.ros_msg.header.stamp.nanosec for m in gt]
    assert stamps == sorted(stamps)
    assert gt[-1].ros_msg.pose.pose.position.x - gt[0].ros_msg.pose.pose.position.x > 0.3
    with Reader(client_bag) as bag:
        assert {c.topic: c.msgtype for c in bag.connections} == {
            "/base_pose_ground_truth": "nav_msgs/msg/Odometry", "/laser1": "sensor_msgs/msg/LaserScan"}
        assert bag.message_count == sum(recorder.message_counts.values())
