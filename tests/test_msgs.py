"""Messages keep ROS field names and defaults; the helpers get angles right."""

import math

import numpy as np
import pytest

from practica import msgs
from practica.msgs import (
    LaserScan,
    Odometry,
    Pose,
    Quaternion,
    Twist,
    quaternion_from_yaw,
    scan_angles,
    wrap_angle,
    yaw_from_quaternion,
)
from practica.viz.scan_points import scan_points_on_map


def test_defaults_follow_ros():
    assert Quaternion() == Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    odom = Odometry()
    assert odom.pose.covariance.shape == (36,) and odom.pose.covariance.dtype == np.float64
    assert odom.header.frame_id == "" and odom.header.stamp.sec == 0
    assert Pose().orientation.w == 1.0


def test_nested_defaults_are_not_shared_between_instances():
    a, b = Twist(), Twist()
    a.linear.x = 1.0
    assert b.linear.x == 0.0


def test_misspelt_field_fails_loudly():
    with pytest.raises(AttributeError):
        Twist().linear.X = 1.0


def test_type_names_in_both_ros_spellings():
    assert Twist.ros2_type() == "geometry_msgs/msg/Twist"
    assert LaserScan.ros1_type() == "sensor_msgs/LaserScan"
    assert msgs.message_type("nav_msgs/Odometry") is Odometry
    with pytest.raises(KeyError, match="no message type"):
        msgs.message_type("foo_msgs/msg/Bar")


def test_equality_compares_arrays_by_value():
    a = LaserScan(ranges=np.array([1.0, 2.0], dtype=np.float32))
    b = LaserScan(ranges=np.array([1.0, 2.0], dtype=np.float32))
    assert a == b
    b.ranges[1] = 3.0
    assert a != b


@pytest.mark.parametrize("yaw", [0.0, 0.3, -2.0, math.pi - 1e-9, 3.0])
def test_yaw_quaternion_round_trip(yaw):
    q = quaternion_from_yaw(yaw)
    assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0)
    assert math.isclose(yaw_from_quaternion(q), yaw, abs_tol=1e-12)


def test_wrap_angle_scalar_and_array():
    assert math.isclose(wrap_angle(3 * math.pi / 2), -math.pi / 2)
    assert math.isclose(wrap_angle(-3 * math.pi / 2), math.pi / 2)
    arr = wrap_angle(np.array([0.0, 2 * math.pi + 0.1, -math.pi]))
    assert np.allclose(arr, [0.0, 0.1, -math.pi])


def _scan(ranges):
    return LaserScan(angle_min=-math.pi / 2, angle_max=math.pi / 2, angle_increment=math.pi / 2,
                     range_min=0.02, range_max=10.0, ranges=np.asarray(ranges, dtype=np.float32))


def test_scan_points_keep_each_beam_at_its_own_angle_after_filtering():
    # the middle beam is "no hit" (= range_max): dropping it must not shift the last beam's bearing
    scan = _scan([1.0, 10.0, 2.0])
    pts = scan_points_on_map(scan)
    assert pts.shape == (2, 2)
    assert np.allclose(pts[0], [0.0, -1.0], atol=1e-7)
    assert np.allclose(pts[1], [0.0, 2.0], atol=1e-7)
    assert np.allclose(scan_angles(scan), [-math.pi / 2, 0.0, math.pi / 2])


def test_scan_points_in_world_frame_and_nan_for_invalid():
    scan = _scan([1.0, float("inf"), 0.01])
    pts = scan_points_on_map(scan, (2.0, 3.0, math.pi / 2), keep_invalid=True)
    assert np.allclose(pts[0], [3.0, 3.0])
    assert np.isnan(pts[1]).all() and np.isnan(pts[2]).all()


def test_to_dict_is_plain_python():
    d = _scan([1.0, 2.0, 3.0]).to_dict()
    assert d["ranges"] == [1.0, 2.0, 3.0] and d["header"]["frame_id"] == ""


def test_no_message_helper_answers_a_graded_piece_in_one_call():
    # Assignment 3's laser_to_world_points is the student's: the message helpers a node imports
    # keep only the LaserScan contract (beam angles, which ranges are returns), not the projection
    assert not hasattr(msgs, "scan_to_points")
    assert {"scan_angles", "valid_ranges_mask"} <= set(msgs.__all__)
