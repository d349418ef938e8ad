"""Recording over ROS 2: ``practica sim --ros2 --record`` (in the simulator process, stamped in
simulated time) and ``ctx.record`` in a client process (types found in the graph) both write
rosbag2 MCAP files that mcap-ros2-support and rosbags read back."""

from __future__ import annotations

import sys
import time

import pytest

pytest.importorskip("rosbags", reason="the record extra is not installed")
read_ros2_messages = pytest.importorskip("mcap_ros2.reader").read_ros2_messages
from rosbags.rosbag2 import Reader  # noqa: E402

pytestmark = [pytest.mark.ros2, pytest.mark.slow]


def _by_topic(path):
    out: dict[str, list] = {}
    for m in read_ros2_messages(str(path)):
        out.setdefault(m.channel.topic, []).append(m)
    return out


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_simulator_and_client_recordings_over_ros2(ros2_context, spawn, tmp_path):
    from practica import msgs as M

    sim_bag, client_bag = tmp_path / "sim.mcap", tmp_path / "client.mcap"
    sim = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", "demo_1robot", "--ros2",
                      "--duration", "8", "--realtime-factor", "2", "--record", str(sim_bag)])
    sim.wait_for_line(lambda line: "simulating demo_1robot" in line, timeout=30)
    node = ros2_context.create_node("driver")
    cmd = node.create_publisher(M.Twist, "/cmd_vel", 10)
    recorder = ros2_context.record(client_bag, topics=["/base_pose_ground_truth", "/clock"], discovery_sec=15.0)
    assert ros2_context.spin_until(lambda: recorder.message_counts["/base_pose_ground_truth"] > 0, 15.0)
    end = time.monotonic() + 2.0
    while time.monotonic() < end:
        cmd.publish(M.Twist(linear=M.Vector3(x=0.5)))
        ros2_context.spin_for(0.1)
    recorder.stop()
    done = sim.wait_for_line(lambda line: line.startswith("recorded"), timeout=40)
    assert sim.proc.wait(timeout=20) == 0, done

    sim_topics = _by_topic(sim_bag)
    assert {"/cmd_vel", "/odom", "/base_pose_ground_truth", "/laser1", "/clock"} <= set(sim_topics)
    assert len(sim_topics["/cmd_vel"]) >= 10  # the client's commands, as the simulator got them
    gt = sim_topics["/base_pose_ground_truth"]
    assert len(gt) > 100
    stamps = [_stamp_ns(m.ros_msg) for m in gt]
    assert stamps == sorted(stamps)
    # the simulator's bag is in simulated time (here 2x the wall): log times are the stamps plus
    # the delivery through DDS back into the process, never before them, and they span what the
    # stamps span (on the wall clock they would span half, and fall behind the stamps)
    lags = [m.log_time_ns - s for m, s in zip(gt, stamps, strict=True)]
    assert min(lags) >= 0, min(lags)
    span_ratio = (gt[-1].log_time_ns - gt[0].log_time_ns) / (stamps[-1] - stamps[0])
    assert 0.8 < span_ratio < 1.25, span_ratio
    assert gt[-1].ros_msg.pose.pose.position.x - gt[0].ros_msg.pose.pose.position.x > 0.5

    client_topics = _by_topic(client_bag)
    assert set(client_topics) == {"/base_pose_ground_truth", "/clock"}
    assert len(client_topics["/base_pose_ground_truth"]) > 50
    with Reader(client_bag) as bag:
        types = {c.topic: c.msgtype for c in bag.connections}
        assert types == {"/base_pose_ground_truth": "nav_msgs/msg/Odometry",
                         "/clock": "rosgraph_msgs/msg/Clock"}
        assert bag.message_count == sum(recorder.message_counts.values())
