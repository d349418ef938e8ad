"""sensor_msgs: LaserScan.

``ranges`` and ``intensities`` are float32 numpy arrays (rclpy hands out ``array.array('f')``;
both index, iterate and ``len()`` the same way). ``ranges[i]`` is the range of the beam at
``angle_min + i * angle_increment``, counter-clockwise, in the frame ``header.frame_id``.
"""

from __future__ import annotations

from ._base import Message, float32_seq, message, sub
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
