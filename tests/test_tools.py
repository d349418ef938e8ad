"""practica.tools: the `ros2 topic/node` commands as functions, on the simulator backend."""

import pytest

from practica import tools
from practica.msgs import LaserScan, Odometry


def test_topic_list_has_mvsim_topics_with_types_and_prints_like_ros2(slam_sim_context):
    topics = tools.topic_list(slam_sim_context)
    assert topics.types()["/cmd_vel"] == ["geometry_msgs/msg/Twist"]
    assert {"/odom", "/laser1", "/collision", "/simul_map"} <= set(topics.names())
    assert "/cmd_vel [geometry_msgs/msg/Twist]" in str(topics).splitlines()


def test_node_info_lists_what_mvsim_publishes_and_subscribes(slam_sim_context):
    info = tools.node_info(slam_sim_context, "mvsim")
    assert list(info.subscribers) == ["/cmd_vel"]
    assert "/laser1" in info.publishers
    assert "Subscribers:" in info.describe()
    assert tools.node_list(slam_sim_context) == ["/mvsim"]


def test_echo_returns_typed_messages_and_reads_latched_topics(slam_sim_context):
    msgs = tools.topic_echo(slam_sim_context, "/odom", count=3)
    assert len(msgs) == 3 and all(isinstance(m, Odometry) for m in msgs)
    grid = tools.topic_echo(slam_sim_context, "/simul_map")[0]  # transient-local: published once at start
    assert grid.info.width > 0
    text = tools.format_message(tools.topic_echo(slam_sim_context, "laser1")[0], max_items=3)
    assert "angle_min:" in text and "(181 values)" in text


def test_echo_times_out_with_an_actionable_error(slam_sim_context):
    node = slam_sim_context.create_node("silent")
    node.create_publisher(LaserScan, "/never", 10)
    with pytest.raises(TimeoutError, match="/never"):
        tools.topic_echo(slam_sim_context, "/never", timeout=0.2)
    with pytest.raises(LookupError, match="not in the graph"):
        tools.topic_echo(slam_sim_context, "/no_such_topic", timeout=0.2)


def test_hz_measures_simulated_rates(slam_sim_context):
    assert tools.topic_hz(slam_sim_context, "/laser1", duration=1.0).rate == pytest.approx(20.0, abs=0.5)
    odom = tools.topic_hz(slam_sim_context, "/odom", duration=1.0)
    assert odom.rate == pytest.approx(50.0, abs=0.5)
    assert "average rate: 50.000" in str(odom)


def test_hz_of_a_silent_topic_is_zero_not_a_hang(slam_sim_context):
    slam_sim_context.create_node("silent").create_publisher(LaserScan, "/never", 10)
    r = tools.topic_hz(slam_sim_context, "/never", duration=0.5)
    assert r.count == 0 and r.rate == 0.0 and "no rate" in str(r)
