"""SimNode publishes MVSim's contract: names, types, frame ids, QoS, rates, watchdog, prefixes."""

import math

import numpy as np
import pytest

import practica
from practica.msgs import (
    Bool,
    LaserScan,
    MapMetaData,
    OccupancyGrid,
    Odometry,
    Polygon,
    PoseWithCovarianceStamped,
    TFMessage,
    Twist,
    yaw_from_quaternion,
)
from practica.node import DurabilityPolicy, QoSProfile

MVSIM_SINGLE_VEHICLE_TOPICS = {
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/odom": "nav_msgs/msg/Odometry",
    "/base_pose_ground_truth": "nav_msgs/msg/Odometry",
    "/collision": "std_msgs/msg/Bool",
    "/chassis_markers": "visualization_msgs/msg/MarkerArray",
    "/chassis_polygon": "geometry_msgs/msg/Polygon",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/laser1": "sensor_msgs/msg/LaserScan",
    "/amcl_pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/particlecloud": "geometry_msgs/msg/PoseArray",
    "/simul_map": "nav_msgs/msg/OccupancyGrid",
    "/simul_map_metadata": "nav_msgs/msg/MapMetaData",
}

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def collect(ctx, node, msg_type, topic, qos=10):
    box = []
    node.create_subscription(msg_type, topic, box.append, qos)
    return box


def test_mvsim_node_publishes_mvsim_topics_with_types(slam_sim_context):
    g = slam_sim_context.graph()
    mvsim = g.node("/mvsim")
    published = {t: ts[0] for t, ts in mvsim.publishers.items()}
    subscribed = {t: ts[0] for t, ts in mvsim.subscribers.items()}
    expected = dict(MVSIM_SINGLE_VEHICLE_TOPICS)
    assert subscribed == {"/cmd_vel": expected.pop("/cmd_vel")}
    assert published == expected


def test_rates_and_frame_ids_follow_mvsim(slam_sim_context):
    client = slam_sim_context.create_node("client")
    scans = collect(slam_sim_context, client, LaserScan, "laser1")
    gt = collect(slam_sim_context, client, Odometry, "base_pose_ground_truth")
    odom = collect(slam_sim_context, client, Odometry, "odom")
    slam_sim_context.spin_for(2.0)
    assert abs(len(scans) - 40) <= 1  # lidar2d.sensor.xml: 0.05 s period
    assert abs(len(gt) - 100) <= 1 and abs(len(odom) - 100) <= 1  # period_ms_publish_tf = 20
    s = scans[-1]
    assert s.header.frame_id == "laser1"
    assert len(s.ranges) == 181 and s.range_max == 30.0
    assert math.isclose(s.angle_min, -math.pi / 2) and math.isclose(s.angle_increment, math.pi / 180)
    assert gt[-1].header.frame_id == "odom" and gt[-1].child_frame_id == "base_link"
    stamps = [m.header.stamp.to_sec() for m in gt]
    assert np.allclose(np.diff(stamps), 0.02)


def test_ground_truth_moves_as_commanded_and_watchdog_stops_after_one_second(slam_sim_context):
    client = slam_sim_context.create_node("driver")
    gt = collect(slam_sim_context, client, Odometry, "base_pose_ground_truth")
    cmd = client.create_publisher(Twist, "cmd_vel", 10)
    twist = Twist()
    twist.linear.x = 0.5
    client.create_timer(0.1, lambda: cmd.publish(twist) if slam_sim_context.now() < 5.0 else None)
    slam_sim_context.spin_for(5.0)
    x_at_5 = gt[-1].pose.pose.position.x
    assert x_at_5 > 22.0 + 1.2  # moved forward along +x (yaw 0)
    assert gt[-1].twist.twist.linear.x > 0.3  # twist in the vehicle frame
    slam_sim_context.spin_for(4.0)  # no commands: MVSim's 1 s watchdog zeroes the command
    moving = gt[-1].twist.twist.linear.x
    assert abs(moving) < 0.05
    assert gt[-1].pose.pose.position.x - x_at_5 < 1.2


def test_latched_map_and_polygon_reach_late_subscribers(slam_sim_context):
    slam_sim_context.spin_for(1.0)
    late = slam_sim_context.create_node("late")
    maps = collect(slam_sim_context, late, OccupancyGrid, "simul_map", LATCHED)
    meta = collect(slam_sim_context, late, MapMetaData, "simul_map_metadata", LATCHED)
    poly = collect(slam_sim_context, late, Polygon, "chassis_polygon", LATCHED)
    statics = collect(slam_sim_context, late, TFMessage, "tf_static", LATCHED)
    slam_sim_context.spin_for(0.01)
    assert len(maps) == 1 and len(meta) == 1 and len(poly) == 1 and len(statics) == 1
    m = maps[0]
    assert m.header.frame_id == "map"
    assert (m.info.width, m.info.height) == (320, 200) and math.isclose(m.info.resolution, 0.25)
    assert math.isclose(m.info.origin.position.x, 0.25) and math.isclose(m.info.origin.position.y, 0.25)
    assert m.data.dtype == np.int8 and m.data.size == 320 * 200
    assert set(np.unique(m.data)) <= set(range(-1, 101))
    assert len(poly[0].points) >= 3
    assert statics[0].transforms[0].child_frame_id == "base_footprint"


def test_fake_localization_amcl_pose_matches_ground_truth(slam_sim_context):
    client = slam_sim_context.create_node("loc")
    amcl = collect(slam_sim_context, client, PoseWithCovarianceStamped, "amcl_pose", LATCHED)
    gt = collect(slam_sim_context, client, Odometry, "base_pose_ground_truth")
    slam_sim_context.spin_for(0.1)
    assert amcl and gt
    assert amcl[-1].pose.pose == gt[-1].pose.pose


def test_collision_topic_reports_a_crash():
    ctx = practica.connect("sim", world="mvsim_slam", seed=0)
    try:
        client = ctx.create_node("crasher")
        hits = collect(ctx, client, Bool, "collision")
        cmd = client.create_publisher(Twist, "cmd_vel", 10)
        t = Twist()
        t.linear.x = 2.0
        t.angular.z = math.pi / 2  # turn to face -y / +y and hit the boundary eventually
        client.create_timer(0.1, lambda: cmd.publish(t))
        for _ in range(6):
            ctx.spin_for(0.5)
        t.angular.z = 0.0
        assert ctx.spin_until(lambda: any(m.data for m in hits), 60.0)
    finally:
        ctx.shutdown()


def test_several_vehicles_are_prefixed_by_name_and_map_is_not():
    ctx = practica.connect("sim", world="demo_2robots", seed=0)
    try:
        g = ctx.graph()
        names = list(ctx.sim.simulator.vehicles)
        assert len(names) == 2
        topics = set(g.topics)
        for n in names:
            assert f"/{n}/cmd_vel" in topics and f"/{n}/base_pose_ground_truth" in topics
            assert f"/{n}/odom" in topics
        assert "/cmd_vel" not in topics
        if ctx.sim.world.grids:
            assert "/simul_map" in topics
    finally:
        ctx.shutdown()


def test_same_seed_same_run_through_the_node_api():
    def run():
        ctx = practica.connect("sim", world="mvsim_slam", seed=3)
        try:
            node = ctx.create_node("d")
            cmd = node.create_publisher(Twist, "cmd_vel", 10)
            t = Twist()
            t.linear.x, t.angular.z = 0.7, 0.3
            node.create_timer(0.1, lambda: cmd.publish(t))
            scans = collect(ctx, node, LaserScan, "laser1")
            ctx.spin_for(3.0)
            p = ctx.sim.vehicle().pose
            return (p.x, p.y, p.yaw), np.asarray(scans[-1].ranges).copy()
        finally:
            ctx.shutdown()

    (pose_a, scan_a), (pose_b, scan_b) = run(), run()
    assert pose_a == pose_b
    assert np.array_equal(scan_a, scan_b)


def test_heading_comes_from_the_quaternion(slam_sim_context):
    client = slam_sim_context.create_node("h")
    gt = collect(slam_sim_context, client, Odometry, "base_pose_ground_truth")
    cmd = client.create_publisher(Twist, "cmd_vel", 10)
    t = Twist()
    t.angular.z = 0.5
    client.create_timer(0.1, lambda: cmd.publish(t))
    slam_sim_context.spin_for(2.0)
    yaw = yaw_from_quaternion(gt[-1].pose.pose.orientation)
    assert math.isclose(yaw, slam_sim_context.sim.vehicle().pose.yaw, abs_tol=1e-9)
    assert yaw > 0.3
    assert abs(gt[-1].twist.twist.linear.y) < 0.05  # differential drive: no sideways twist


@pytest.mark.parametrize("v,w", [(float("nan"), 0.0), (float("inf"), 1.0), (1e12, -1e12), (0.5, float("-inf"))])
def test_nan_or_absurd_cmd_vel_never_corrupts_the_physics(slam_sim_context, v, w):
    client = slam_sim_context.create_node("fuzzer")
    cmd = client.create_publisher(Twist, "cmd_vel", 10)
    bad = Twist()
    bad.linear.x, bad.angular.z = v, w
    with pytest.warns(RuntimeWarning):
        cmd.publish(bad)
        slam_sim_context.spin_for(0.5)
    p = slam_sim_context.sim.vehicle().pose
    assert all(math.isfinite(c) for c in (p.x, p.y, p.yaw))
    fine = Twist()
    fine.linear.x = 0.5
    cmd.publish(fine)
    slam_sim_context.spin_for(1.0)
    p2 = slam_sim_context.sim.vehicle().pose
    assert all(math.isfinite(c) for c in (p2.x, p2.y, p2.yaw))
    # the map boundary is a wall: whatever was commanded, the robot is still inside it
    assert 0.25 <= p2.x <= 80.25 and 0.25 <= p2.y <= 50.25


def test_state_topics_follow_listeners_that_come_and_go_mid_run(slam_sim_context):
    """The simulator builds state messages only for topics somebody hears, and learns who hears
    from the graph: a subscriber that joins mid-run gets the next publish, and one that joins,
    leaves and joins again on another node is served each time."""
    ctx = slam_sim_context
    ctx.spin_for(0.5)  # nobody listens to /odom yet
    watcher = ctx.create_node("late_watcher")
    got: list[Odometry] = []
    sub = watcher.create_subscription(Odometry, "odom", got.append, 10)
    ctx.spin_for(0.1)
    assert got, "a subscriber that joined mid-run received nothing"
    watcher.destroy_subscription(sub)
    got.clear()
    ctx.spin_for(0.1)
    assert not got
    other = ctx.create_node("later_watcher")
    again: list[Odometry] = []
    other.create_subscription(Odometry, "odom", again.append, 10)
    ctx.spin_for(0.1)
    assert again and again[-1].header.stamp.sec * 1e9 + again[-1].header.stamp.nanosec >= 0.6e9
