"""Waiting for the graph instead of sleeping: ``Node.wait_for_node`` (rclpy's), and the tools the
notebooks' connect cells use, against real rclpy processes on a private domain."""

from __future__ import annotations

import pytest

from practica import tools

pytestmark = pytest.mark.ros2


def test_wait_for_node_sees_a_plain_rclpy_node_of_another_process(ros2_context, spawn):
    ros2_context.start()
    node = ros2_context.create_node("waiter")
    assert not node.wait_for_node("/nobody_here", 0.3)
    peer = spawn("talk", "/odom_wait", "odom", "--rate", "20")
    peer.wait_for_line(lambda line: line == "READY", timeout=30)
    assert node.wait_for_node("/peer_talk", 15.0)
    info = tools.wait_for_node(ros2_context, "/peer_talk", publishes=["/odom_wait"], timeout=15.0)
    assert "/odom_wait" in info.publishers
    # a topic discovered a moment after its node: echo waits for it within its timeout
    odom = tools.topic_echo(ros2_context, "/odom_wait", timeout=10.0)[0]
    assert odom.header.frame_id == "odom"


def test_wait_for_simulator_says_what_to_start_when_nothing_is_there(ros2_context):
    ros2_context.start()
    with pytest.raises(TimeoutError) as err:
        tools.wait_for_simulator(ros2_context, "demo_1robot", timeout=1.0)
    assert str(err.value) == ("no /mvsim after 1 s: start `practica sim demo_1robot --ros2` or MVSim "
                              "(`ros2 launch mvsim demo_1robot.launch.py`)")
