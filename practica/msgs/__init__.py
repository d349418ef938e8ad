"""ROS-shaped messages: the same field names, types and defaults as the ROS 2 interfaces.

Student code builds and reads these on every backend; the ROS backends convert them to and from
the real ROS types at the edge. Import them flat (``from practica.msgs import Twist``) or by ROS
package (``from practica.msgs.geometry_msgs import Twist``).
"""

from ._base import REGISTRY, Message
from .builtin_interfaces import Duration, Time
from .geometry_msgs import (
    Point,
    Point32,
    Polygon,
    PolygonStamped,
    Pose,
    Pose2D,
    PoseArray,
    PoseStamped,
    PoseWithCovariance,
    PoseWithCovarianceStamped,
    Quaternion,
    Transform,
    TransformStamped,
    Twist,
    TwistStamped,
    TwistWithCovariance,
    Vector3,
)
from .helpers import (
    quaternion_from_yaw,
    scan_angles,
    valid_ranges_mask,
    wrap_angle,
    yaw_from_pose,
    yaw_from_quaternion,
)
from .nav_msgs import MapMetaData, OccupancyGrid, Odometry
from .rosgraph_msgs import Clock
from .sensor_msgs import Imu, LaserScan
from .std_msgs import Bool, ColorRGBA, Float64, Header, String
from .tf2_msgs import TFMessage
from .visualization_msgs import Marker, MarkerArray


def message_type(name: str) -> type[Message]:
    """The message class for a ROS type name (``geometry_msgs/msg/Twist`` or ``geometry_msgs/Twist``)."""
    if "/msg/" not in name and name.count("/") == 1:
        pkg, base = name.split("/")
        name = f"{pkg}/msg/{base}"
    try:
        return REGISTRY[name]
    except KeyError:
        raise KeyError(f"practica has no message type {name!r}; known: {sorted(REGISTRY)}") from None


__all__ = [
    "Bool", "Clock", "ColorRGBA", "Duration", "Float64", "Header", "Imu", "LaserScan", "MapMetaData",
    "Marker",
    "MarkerArray", "Message", "OccupancyGrid", "Odometry", "Point", "Point32", "Polygon",
    "PolygonStamped", "Pose", "Pose2D", "PoseArray", "PoseStamped", "PoseWithCovariance",
    "PoseWithCovarianceStamped", "Quaternion", "String", "TFMessage", "Time", "Transform",
    "TransformStamped", "Twist", "TwistStamped", "TwistWithCovariance", "Vector3",
    "message_type", "quaternion_from_yaw", "scan_angles", "valid_ranges_mask",
    "wrap_angle", "yaw_from_pose", "yaw_from_quaternion",
]
