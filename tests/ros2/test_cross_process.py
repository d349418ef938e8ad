"""practica nodes against a plain rclpy program in another process, over real DDS on loopback."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from practica import msgs as M
from practica.node.qos import qos_profile_latched, qos_profile_sensor_data

pytestmark = pytest.mark.ros2

DISCOVERY = 10.0  # generous bound; on loopback discovery takes about a second


def test_subscriber_started_first_connects_when_the_publisher_process_appears(ros2_context, spawn):
    node = ros2_context.create_node("scan_listener")
    scans: list[M.LaserScan] = []
    node.create_subscription(M.LaserScan, "/laser1", scans.append, 10)
    assert not ros2_context.spin_until(lambda: scans, 0.2)  # nobody publishes yet
    spawn("talk", "/laser1", "scan", "--rate", "50")
    assert ros2_context.spin_until(lambda: len(scans) >= 3, DISCOVERY)
    s = scans[-1]
    assert s.header.frame_id == "laser1" and s.header.stamp.nanosec == 500
    assert s.angle_increment == 0.125 and s.range_max == 30.0
    assert isinstance(s.ranges, np.ndarray) and s.ranges.dtype == np.float32 and s.ranges.size == 1440
    np.testing.assert_array_equal(s.ranges, (np.arange(1440) % 64 * 0.25).astype(np.float32))
    # data can flow a moment before the graph cache has the peer's node name (it travels on
    # ros_discovery_info separately), so the graph is awaited, not sampled once
    assert ros2_context.spin_until(lambda: node.count_publishers("/laser1") == 1
                          and ("peer_talk", "/") in ros2_context.backend.get_node_names_and_namespaces(), DISCOVERY)


def test_practica_publisher_reaches_a_plain_rclpy_subscriber(ros2_context, spawn):
    node = ros2_context.create_node("odom_pub")
    pub = node.create_publisher(M.Odometry, "/odom", 10)
    echo = spawn("echo", "/odom", "odom")
    echo.wait_for_line(lambda line: line == "READY")
    assert ros2_context.spin_until(lambda: pub.get_subscription_count() > 0, DISCOVERY)
    msg = M.Odometry(header=M.Header(frame_id="odom"), child_frame_id="base_link")
    msg.pose.pose.position.x, msg.pose.pose.position.y = 1.25, -0.5
    msg.pose.pose.orientation = M.Quaternion(z=0.6, w=0.8)
    msg.twist.twist.linear.x = 0.5
    deadline = time.monotonic() + DISCOVERY
    while not any(line.startswith("{") for line in echo.lines) and time.monotonic() < deadline:
        pub.publish(msg)
        ros2_context.spin_for(0.05)
    got = json.loads(echo.wait_for_line(lambda line: line.startswith("{"), timeout=1.0))
    assert got == {"frame_id": "odom", "child": "base_link", "x": 1.25, "y": -0.5, "qz": 0.6, "vx": 0.5}


def test_killed_publisher_process_stops_data_and_spin_until_times_out(ros2_context, spawn):
    node = ros2_context.create_node("odom_listener")
    got: list[M.Odometry] = []
    node.create_subscription(M.Odometry, "/odom_kill", got.append, 10)
    talker = spawn("talk", "/odom_kill", "odom", "--rate", "50")
    assert ros2_context.spin_until(lambda: len(got) >= 2, DISCOVERY)
    talker.proc.kill()
    talker.proc.wait(timeout=5)
    ros2_context.spin_for(0.3)  # drain what was in flight
    n = len(got)
    t0 = ros2_context.now()
    assert not ros2_context.spin_until(lambda: len(got) > n, 0.5)
    assert ros2_context.now() - t0 >= 0.5  # it waited its whole timeout on the context's clock
    assert len(got) == n


def test_transient_local_map_reaches_a_late_joining_process(ros2_context, spawn):
    node = ros2_context.create_node("map_server")
    pub = node.create_publisher(M.OccupancyGrid, "/simul_map", qos_profile_latched)
    grid = M.OccupancyGrid(header=M.Header(frame_id="map"), data=((np.arange(1200) % 101) - 1).astype(np.int8))
    grid.info.resolution, grid.info.width, grid.info.height = 0.25, 40, 30
    pub.publish(grid)  # published once, before anyone listens
    ros2_context.start()  # answer the late joiner's discovery in the background
    echo = spawn("echo", "/simul_map", "map", "--qos", "latched")
    got = json.loads(echo.wait_for_line(lambda line: line.startswith("{"), timeout=DISCOVERY))
    assert got == {"frame_id": "map", "w": 40, "h": 30, "sum": int(grid.data.astype(int).sum()), "n": 1200}


def test_late_practica_subscriber_gets_a_latched_map_from_another_process(ros2_context, spawn):
    talker = spawn("talk", "/simul_map2", "map", "--qos", "latched")
    talker.wait_for_line(lambda line: line == "READY")
    node = ros2_context.create_node("late_joiner")
    maps: list[M.OccupancyGrid] = []
    node.create_subscription(M.OccupancyGrid, "/simul_map2", maps.append, qos_profile_latched)
    assert ros2_context.spin_until(lambda: maps, DISCOVERY)
    assert maps[0].info.width == 40 and maps[0].data.dtype == np.int8 and maps[0].data.size == 1200
    # a volatile subscriber joining late gets nothing: ROS does not replay to it
    vol: list[M.OccupancyGrid] = []
    node.create_subscription(M.OccupancyGrid, "/simul_map2", vol.append, 1)
    assert not ros2_context.spin_until(lambda: vol, 1.5)


def test_reliable_subscriber_never_hears_a_sensor_data_publisher(ros2_context, spawn):
    node = ros2_context.create_node("picky")
    reliable: list[M.LaserScan] = []
    best_effort: list[M.LaserScan] = []
    node.create_subscription(M.LaserScan, "/scan_be", reliable.append, 10)
    node.create_subscription(M.LaserScan, "/scan_be", best_effort.append, qos_profile_sensor_data)
    spawn("talk", "/scan_be", "scan", "--rate", "50", "--qos", "sensor")
    assert ros2_context.spin_until(lambda: len(best_effort) >= 3, DISCOVERY)
    ros2_context.spin_for(0.2)
    assert reliable == []  # requested RELIABLE, offered BEST_EFFORT: incompatible, silently
    infos = node.get_publishers_info_by_topic("/scan_be")
    assert [i.qos_profile.reliability.name for i in infos] == ["BEST_EFFORT"]


def test_best_effort_subscriber_hears_a_reliable_publisher(ros2_context):
    a, b = ros2_context.create_node("rel_pub"), ros2_context.create_node("be_sub")
    pub = a.create_publisher(M.Twist, "/cmd_vel_q", 10)
    got: list[M.Twist] = []
    b.create_subscription(M.Twist, "/cmd_vel_q", got.append, qos_profile_sensor_data)
    assert ros2_context.spin_until(lambda: pub.get_subscription_count() == 1, DISCOVERY)
    pub.publish(M.Twist(linear=M.Vector3(x=0.3)))
    assert ros2_context.spin_until(lambda: got, 2.0) and got[0].linear.x == 0.3
