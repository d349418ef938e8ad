"""Runs recorded as rosbag2 MCAP on the simulator backend (no ROS install), read back with two
readers that share nothing with the writer's layout code: mcap-ros2-support decodes every
message from the schema text stored in the file (as Foxglove does), and rosbags opens the file
as a rosbag2 storage (as ``ros2 bag info`` does: topics, types, counts, QoS, duration)."""

from __future__ import annotations

import subprocess
import sys

import pytest

import practica
from practica import msgs as M

pytest.importorskip("rosbags", reason="the record extra is not installed")
read_ros2_messages = pytest.importorskip("mcap_ros2.reader").read_ros2_messages
from rosbags.rosbag2 import Reader  # noqa: E402

TOPICS = ["/base_pose_ground_truth", "/laser1", "/cmd_vel", "/chassis_markers", "/odom"]


def _read(path):
    by_topic: dict[str, list] = {}
    schemas = {}
    for m in read_ros2_messages(str(path)):
        by_topic.setdefault(m.channel.topic, []).append(m)
        schemas[m.channel.topic] = (m.schema.name, m.schema.encoding, m.channel.message_encoding)
    return by_topic, schemas


def test_ctx_record_writes_a_rosbag2_mcap_that_independent_readers_decode(tmp_path):
    path = tmp_path / "drive.mcap"
    with practica.connect("sim", world="demo_1robot") as ctx:
        driver = ctx.create_node("driver")
        cmd = driver.create_publisher(M.Twist, "/cmd_vel", 10)
        sent = []

        def tick():
            msg = M.Twist(linear=M.Vector3(x=0.5))
            cmd.publish(msg)
            sent.append(msg)

        driver.create_timer(0.1, tick)
        recorder = ctx.record(path, topics=TOPICS)
        ctx.spin_for(3.0)
        counts = recorder.message_counts
        assert recorder.stop() == path
    assert counts["/cmd_vel"] == len(sent) == 30
    by_topic, schemas = _read(path)
    assert set(by_topic) == set(TOPICS) and {t: len(v) for t, v in by_topic.items()} == counts
    assert schemas["/laser1"] == ("sensor_msgs/msg/LaserScan", "ros2msg", "cdr")
    assert schemas["/base_pose_ground_truth"][0] == "nav_msgs/msg/Odometry"
    assert schemas["/chassis_markers"][0] == "visualization_msgs/msg/MarkerArray"
    gt = by_topic["/base_pose_ground_truth"]
    assert 140 <= len(gt) <= 151  # 50 Hz for 3 simulated seconds
    stamps = [m.ros_msg.header.stamp.sec * 10**9 + m.ros_msg.header.stamp.nanosec for m in gt]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    # on the in-process bus a message is received at the simulated instant it was stamped
    assert stamps == [m.log_time_ns for m in gt]
    assert gt[-1].ros_msg.pose.pose.position.x > gt[0].ros_msg.pose.pose.position.x + 0.5  # it drove
    assert all(m.ros_msg.linear.x == 0.5 for m in by_topic["/cmd_vel"])
    scan = by_topic["/laser1"][0].ros_msg
    assert scan.header.frame_id == "laser1" and len(scan.ranges) > 0 and scan.range_max > 0
    marker = by_topic["/chassis_markers"][0].ros_msg.markers[0]
    assert marker.ns == "mvsim.chassis_shape" and marker.texture_resource == ""  # ROS default filled

    with Reader(path) as bag:
        assert bag.message_count == sum(counts.values())
        conns = {c.topic: c for c in bag.connections}
        assert {t: c.msgtype for t, c in conns.items()}["/odom"] == "nav_msgs/msg/Odometry"
        assert {t: c.msgcount for t, c in conns.items()} == counts
        markers_qos = conns["/chassis_markers"].ext.offered_qos_profiles[0]
        assert markers_qos.durability.name == "TRANSIENT_LOCAL"  # the publisher's, as offered
        assert bag.duration > 2.8e9


def test_practica_sim_record_headless(tmp_path):
    path = tmp_path / "run.mcap"
    run = subprocess.run([sys.executable, "-m", "practica.cli", "sim", "demo_1robot", "--duration", "2",
                          "--cmd-vel", "0.4", "0.0", "--record", str(path),
                          "--record-topics", "/odom", "/base_pose_ground_truth"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "recorded" in run.stdout
    by_topic, _ = _read(path)
    assert set(by_topic) == {"/odom", "/base_pose_ground_truth"}
    assert 95 <= len(by_topic["/odom"]) <= 101
    xs = [m.ros_msg.pose.pose.position.x for m in by_topic["/base_pose_ground_truth"]]
    assert xs[-1] - xs[0] > 0.3  # the constant --cmd-vel drove it
    bad = subprocess.run([sys.executable, "-m", "practica.cli", "sim", "demo_1robot", "--duration", "1",
                          "--record", str(tmp_path / "x.mcap"), "--record-topics", "/nope"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "/nope" in bad.stderr and "Traceback" not in bad.stderr


def test_recording_an_unknown_topic_says_how(tmp_path):
    with practica.connect("sim", world="demo_1robot") as ctx, pytest.raises(ValueError, match="MessageClass"):
        ctx.record(tmp_path / "x.mcap", topics=["/not_there"])
