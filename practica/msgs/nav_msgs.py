"""nav_msgs: Odometry, OccupancyGrid, MapMetaData.

Odometry's pose is in ``header.frame_id`` (``odom``); its twist is in ``child_frame_id``
(``base_link``): for a differential drive, ``twist.twist.linear.y`` is ~0 and the heading must be
taken from ``pose.pose.orientation``, never from the twist.
"""

from __future__ import annotations

from ._base import Message, int8_seq, message, sub
from .builtin_interfaces import Time
from .geometry_msgs import Pose, PoseWithCovariance, TwistWithCovariance
from .std_msgs import Header


@message("nav_msgs/msg/Odometry")
class Odometry(Message):
    header: Header = sub(Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = sub(PoseWithCovariance)
    twist: TwistWithCovariance = sub(TwistWithCovariance)


@message("nav_msgs/msg/MapMetaData")
class MapMetaData(Message):
    map_load_time: Time = sub(Time)
    resolution: float = 0.0  # m/cell
    width: int = 0  # cells
    height: int = 0  # cells
    origin: Pose = sub(Pose)  # pose of cell (0,0)'s corner in the map frame


@message("nav_msgs/msg/OccupancyGrid")
class OccupancyGrid(Message):
    header: Header = sub(Header)
    info: MapMetaData = sub(MapMetaData)
    data: object = int8_seq()  # int8, row-major from (0,0); 0..100 occupancy, -1 unknown
