"""sensor_msgs: LaserScan and Imu.

``ranges`` and ``intensities`` are float32 numpy arrays (rclpy hands out ``array.array('f')``;
both index, iterate and ``len()`` the same way). ``ranges[i]`` is the range of the beam at
``angle_min + i * angle_increment``, counter-clockwise, in the frame ``header.frame_id``.

``Imu`` follows REP 145: angular velocity (rad/s) and linear acceleration (m/s^2, gravity
included: +9.81 on z at rest) in the sensor frame; covariances are row-major 3x3 float64 arrays;
``orientation_covariance[0] = -1`` means the sensor gives no orientation.
"""

from __future__ import annotations

from ._base import Message, float32_seq, float_array, message, sub
from .geometry_msgs import Quaternion, Vector3
from .std_msgs import Header


@message("sensor_msgs/msg/LaserScan")
class LaserScan(Message):
    header: Header = sub(Header)
    angle_min: float = 0.0  # rad
    angle_max: float = 0.0  # rad
    angle_increment: float = 0.0  # rad between beams
    time_increment: float = 0.0  # s between beams
    scan_time: float = 0.0  # s between scans
    range_min: float = 0.0  # m
    range_max: float = 0.0  # m
    ranges: object = float32_seq()  # m
    intensities: object = float32_seq()


@message("sensor_msgs/msg/Imu")
class Imu(Message):
    header: Header = sub(Header)
    orientation: Quaternion = sub(Quaternion)
    orientation_covariance: object = float_array(9)
    angular_velocity: Vector3 = sub(Vector3)  # rad/s
    angular_velocity_covariance: object = float_array(9)
    linear_acceleration: Vector3 = sub(Vector3)  # m/s^2
    linear_acceleration_covariance: object = float_array(9)
