"""practica <-> rclpy conversions: every type with a wheel round-trips exactly, through memory and
through rclpy's own CDR serialization; big arrays go through buffers, not Python loops."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from practica import msgs as M

pytestmark = pytest.mark.ros2

conv = pytest.importorskip("practica.backends.ros2.conversions", exc_type=Exception)
try:
    import tf2_msgs.msg  # noqa: F401
    HAVE_TF2_MSGS = True
except ImportError:
    HAVE_TF2_MSGS = False


def _hdr(frame: str = "f") -> M.Header:
    return M.Header(stamp=M.Time(sec=12, nanosec=345), frame_id=frame)


def _pose(x: float = 1.5) -> M.Pose:
    return M.Pose(position=M.Point(x=x, y=-2.25, z=0.5), orientation=M.Quaternion(z=0.6, w=0.8))


def samples() -> dict[str, M.Message]:
    """One non-default instance of every practica type (float32-exact values where ROS has float)."""
    cov = np.arange(36, dtype=np.float64) * 0.5
    marker = M.Marker(header=_hdr("base_link"), ns="mvsim.chassis_shape", id=3, type=M.Marker.LINE_STRIP,
                      action=0, pose=_pose(), scale=M.Vector3(x=0.05, y=0.05, z=0.02),
                      color=M.ColorRGBA(r=0.5, g=0.25, b=1.0, a=0.75), lifetime=M.Duration(sec=1, nanosec=2),
                      frame_locked=True, points=[M.Point(x=1.0), M.Point(y=2.0)],
                      colors=[M.ColorRGBA(r=1.0, a=1.0)], text="chassis", mesh_resource="package://x",
                      mesh_use_embedded_materials=True)
    grid = M.OccupancyGrid(header=_hdr("map"),
                           info=M.MapMetaData(map_load_time=M.Time(sec=1), resolution=0.25, width=40,
                                              height=30, origin=_pose(0.25)),
                           data=((np.arange(1200) % 102) - 1).astype(np.int8))
    out: dict[str, M.Message] = {
        "builtin_interfaces/msg/Time": M.Time(sec=5, nanosec=999_999_999),
        "builtin_interfaces/msg/Duration": M.Duration(sec=-1, nanosec=7),
        "std_msgs/msg/Header": _hdr(),
        "std_msgs/msg/Bool": M.Bool(data=True),
        "std_msgs/msg/Float64": M.Float64(data=0.1),
        "std_msgs/msg/String": M.String(data="héllo"),
        "std_msgs/msg/ColorRGBA": M.ColorRGBA(r=0.5, g=0.25, b=0.125, a=1.0),
        "geometry_msgs/msg/Vector3": M.Vector3(x=0.1, y=0.2, z=0.3),
        "geometry_msgs/msg/Point": M.Point(x=1e-9, y=-3.0, z=1e9),
        "geometry_msgs/msg/Point32": M.Point32(x=0.5, y=-0.25, z=8.0),
        "geometry_msgs/msg/Quaternion": M.Quaternion(x=0.0, y=0.0, z=0.6, w=0.8),
        "geometry_msgs/msg/Pose": _pose(),
        "geometry_msgs/msg/Pose2D": M.Pose2D(x=1.0, y=2.0, theta=0.3),
        "geometry_msgs/msg/PoseStamped": M.PoseStamped(header=_hdr(), pose=_pose()),
        "geometry_msgs/msg/PoseWithCovariance": M.PoseWithCovariance(pose=_pose(), covariance=cov),
        "geometry_msgs/msg/PoseWithCovarianceStamped": M.PoseWithCovarianceStamped(
            header=_hdr("map"), pose=M.PoseWithCovariance(pose=_pose(), covariance=cov)),
        "geometry_msgs/msg/PoseArray": M.PoseArray(header=_hdr("map"), poses=[_pose(1.0), _pose(2.0)]),
        "geometry_msgs/msg/Twist": M.Twist(linear=M.Vector3(x=0.4), angular=M.Vector3(z=-0.7)),
        "geometry_msgs/msg/TwistStamped": M.TwistStamped(header=_hdr(), twist=M.Twist(linear=M.Vector3(x=1.0))),
        "geometry_msgs/msg/TwistWithCovariance": M.TwistWithCovariance(
            twist=M.Twist(angular=M.Vector3(z=0.2)), covariance=cov),
        "geometry_msgs/msg/Transform": M.Transform(translation=M.Vector3(x=0.2), rotation=M.Quaternion(z=1.0, w=0.0)),
        "geometry_msgs/msg/TransformStamped": M.TransformStamped(
            header=_hdr("base_link"), child_frame_id="laser1", transform=M.Transform(translation=M.Vector3(z=0.3))),
        "geometry_msgs/msg/Polygon": M.Polygon(points=[M.Point32(x=0.5, y=0.25), M.Point32(x=-0.5, y=0.25)]),
        "geometry_msgs/msg/PolygonStamped": M.PolygonStamped(
            header=_hdr(), polygon=M.Polygon(points=[M.Point32(x=1.0)])),
        "nav_msgs/msg/Odometry": M.Odometry(
            header=_hdr("odom"), child_frame_id="base_link",
            pose=M.PoseWithCovariance(pose=_pose(), covariance=cov),
            twist=M.TwistWithCovariance(twist=M.Twist(linear=M.Vector3(x=0.5)), covariance=cov[::-1].copy())),
        "nav_msgs/msg/MapMetaData": grid.info,
        "nav_msgs/msg/OccupancyGrid": grid,
        "sensor_msgs/msg/LaserScan": M.LaserScan(
            header=_hdr("laser1"), angle_min=-1.5, angle_max=1.5, angle_increment=0.125, time_increment=0.0,
            scan_time=0.0625, range_min=0.125, range_max=30.0,
            ranges=(np.arange(1440) % 64 * 0.25).astype(np.float32),
            intensities=np.ones(1440, dtype=np.float32)),
        "sensor_msgs/msg/Imu": M.Imu(
            header=_hdr("imu"), orientation=M.Quaternion(z=0.6, w=0.8),
            orientation_covariance=np.arange(9, dtype=np.float64) * 0.25,
            angular_velocity=M.Vector3(z=0.5), angular_velocity_covariance=np.full(9, 1e-6),
            linear_acceleration=M.Vector3(x=0.25, z=9.81),
            linear_acceleration_covariance=np.full(9, 4e-4)),
        "visualization_msgs/msg/Marker": marker,
        "visualization_msgs/msg/MarkerArray": M.MarkerArray(markers=[marker, M.Marker(id=4)]),
        "rosgraph_msgs/msg/Clock": M.Clock(clock=M.Time(sec=12, nanosec=34)),
    }
    if HAVE_TF2_MSGS:  # built by `practica setup ros2` (there is no PyPI wheel)
        tx = M.TransformStamped(header=M.Header(stamp=M.Time(sec=5, nanosec=6), frame_id="odom"),
                                child_frame_id="base_link")
        tx.transform.translation.x, tx.transform.rotation.z, tx.transform.rotation.w = 1.5, 0.6, 0.8
        out["tf2_msgs/msg/TFMessage"] = M.TFMessage(transforms=[tx, M.TransformStamped(child_frame_id="laser1")])
    return out


def test_every_type_with_a_wheel_has_a_sample_and_a_converter():
    support = conv.supported_types()
    missing = sorted(t for t, ok in support.items() if not ok)
    # tf2_msgs has no PyPI wheel: `practica setup ros2` builds it (make setup-test runs it)
    assert missing == ([] if HAVE_TF2_MSGS else ["tf2_msgs/msg/TFMessage"])
    assert sorted(samples()) == sorted(t for t, ok in support.items() if ok)


@pytest.mark.parametrize("type_name", sorted(samples()))
def test_round_trip_in_memory_is_exact(type_name):
    msg = samples()[type_name]
    ros = conv.message_to_ros(msg)
    assert type(ros).__module__.split(".")[0] == type_name.split("/")[0]
    back = conv.message_from_ros(ros, type(msg))
    assert type(back) is type(msg) and back == msg


@pytest.mark.parametrize("type_name", sorted(samples()))
def test_round_trip_through_ros_serialization_is_exact(type_name):
    from rclpy.serialization import deserialize_message, serialize_message

    msg = samples()[type_name]
    ros_cls = conv.ros_message_class(type(msg))
    wire = serialize_message(conv.message_to_ros(msg))
    back = conv.message_from_ros(deserialize_message(wire, ros_cls))  # type looked up by ROS name
    assert back == msg


def test_rclpy_built_messages_convert_with_ros_defaults():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan

    scan = conv.message_from_ros(LaserScan(ranges=[1.0, 2.0]))
    assert isinstance(scan, M.LaserScan) and scan.ranges.dtype == np.float32
    assert list(scan.ranges) == [1.0, 2.0]
    odom = conv.message_from_ros(Odometry())
    assert odom == M.Odometry() and odom.pose.pose.orientation.w == 1.0


def test_ints_and_lists_from_students_are_accepted():
    from rclpy.serialization import serialize_message

    twist = M.Twist(linear=M.Vector3(x=1))  # an int where ROS wants a double
    assert conv.message_to_ros(twist).linear.x == 1.0 and isinstance(conv.message_to_ros(twist).linear.x, float)
    scan = M.LaserScan(ranges=[1.0, 2.5, 3.0])  # a plain list instead of a numpy array
    assert len(serialize_message(conv.message_to_ros(scan))) > 12


def test_big_arrays_convert_through_buffers_not_loops():
    """Outbound, rclpy's message holds the student's array itself; inbound, the practica array
    views rclpy's buffer. (What that saves, per message size, is a figure: bench/ros_latency.py.)"""
    scan = M.LaserScan(ranges=np.random.default_rng(0).random(1440, dtype=np.float32))
    grid = M.OccupancyGrid(data=np.zeros(2000 * 2000, dtype=np.int8))
    grid.info.width = grid.info.height = 2000
    for msg, field in ((scan, "ranges"), (grid, "data")):
        ros = conv.message_to_ros(msg)
        assert np.shares_memory(np.asarray(getattr(ros, field)), getattr(msg, field))
        back = conv.message_from_ros(ros, type(msg))
        assert np.shares_memory(getattr(back, field), np.asarray(getattr(ros, field)))


@pytest.mark.skipif(HAVE_TF2_MSGS, reason="tf2_msgs is installed (practica setup ros2): /tf is not skipped")
def test_tf_publisher_is_skipped_with_one_warning(ros2_context, caplog):
    node = ros2_context.create_node("tf_user")
    with caplog.at_level(logging.WARNING, logger="practica.backends.ros2"):
        from practica.backends.ros2 import backend as b

        b._warned_missing.discard("tf2_msgs/msg/TFMessage")
        pub = node.create_publisher(M.TFMessage, "/tf", 10)
        node.create_publisher(M.TFMessage, "/tf_static", 1)
        pub.publish(M.TFMessage(transforms=[M.TransformStamped()]))  # dropped, no error
    warnings = [r for r in caplog.records if "tf2_msgs" in r.getMessage()]
    assert len(warnings) == 1 and "/opt/ros" in warnings[0].getMessage()
    assert pub.get_subscription_count() == 0


def test_time_and_qos_helpers_share_the_ros1_vocabulary():
    from practica.node.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    t = M.Time(sec=3, nanosec=7)
    assert conv.time_from_ros(conv.time_to_ros(t)) == t and conv.time_to_ros(t).nanosec == 7
    d = M.Duration(sec=1, nanosec=2)
    assert conv.duration_from_ros(conv.duration_to_ros(d)) == d
    qos = QoSProfile(depth=5, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.BEST_EFFORT)
    assert conv.qos_from_ros(conv.qos_to_ros(qos)) == qos


def test_both_conversion_modules_export_one_vocabulary():
    from pathlib import Path

    ros1 = Path(conv.__file__).parents[1] / "ros1" / "conversions.py"
    text = ros1.read_text()
    start = text.index("__all__ = [")
    ros1_names = set(eval(text[start + len("__all__ = "):text.index("]", start) + 1]))  # noqa: S307
    assert set(conv.__all__) - ros1_names == {"qos_from_ros"}  # ROS 1 graphs carry no QoS
    assert ros1_names - set(conv.__all__) == {"ros_wire_class"}  # numpy_msg classes: ROS 1 only
