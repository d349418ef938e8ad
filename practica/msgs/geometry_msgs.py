"""geometry_msgs: points, poses, twists, transforms and polygons, with ROS field names and defaults.

Quaternions default to the identity (w = 1), as in ROS 2.
"""

from __future__ import annotations

from ._base import Message, float_array, message, seq, sub
from .std_msgs import Header


@message("geometry_msgs/msg/Vector3")
class Vector3(Message):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@message("geometry_msgs/msg/Point")
class Point(Message):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@message("geometry_msgs/msg/Point32")
class Point32(Message):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@message("geometry_msgs/msg/Quaternion")
class Quaternion(Message):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


@message("geometry_msgs/msg/Pose")
class Pose(Message):
    position: Point = sub(Point)
    orientation: Quaternion = sub(Quaternion)


@message("geometry_msgs/msg/Pose2D")
class Pose2D(Message):
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0


@message("geometry_msgs/msg/PoseStamped")
class PoseStamped(Message):
    header: Header = sub(Header)
    pose: Pose = sub(Pose)


@message("geometry_msgs/msg/PoseWithCovariance")
class PoseWithCovariance(Message):
    pose: Pose = sub(Pose)
    covariance: object = float_array(36)  # float64[36], row-major (x, y, z, rot x, rot y, rot z)


@message("geometry_msgs/msg/PoseWithCovarianceStamped")
class PoseWithCovarianceStamped(Message):
    header: Header = sub(Header)
    pose: PoseWithCovariance = sub(PoseWithCovariance)


@message("geometry_msgs/msg/PoseArray")
class PoseArray(Message):
    header: Header = sub(Header)
    poses: list[Pose] = seq()


@message("geometry_msgs/msg/Twist")
class Twist(Message):
    linear: Vector3 = sub(Vector3)
    angular: Vector3 = sub(Vector3)


@message("geometry_msgs/msg/TwistStamped")
class TwistStamped(Message):
    header: Header = sub(Header)
    twist: Twist = sub(Twist)


@message("geometry_msgs/msg/TwistWithCovariance")
class TwistWithCovariance(Message):
    twist: Twist = sub(Twist)
    covariance: object = float_array(36)


@message("geometry_msgs/msg/Transform")
class Transform(Message):
    translation: Vector3 = sub(Vector3)
    rotation: Quaternion = sub(Quaternion)


@message("geometry_msgs/msg/TransformStamped")
class TransformStamped(Message):
    header: Header = sub(Header)
    child_frame_id: str = ""
    transform: Transform = sub(Transform)


@message("geometry_msgs/msg/Polygon")
class Polygon(Message):
    points: list[Point32] = seq()


@message("geometry_msgs/msg/PolygonStamped")
class PolygonStamped(Message):
    header: Header = sub(Header)
    polygon: Polygon = sub(Polygon)
