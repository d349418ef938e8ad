"""Small, exact helpers that every robotics student rewrites (and gets subtly wrong).

- yaw <-> quaternion for planar robots (z-axis rotations, right-handed, radians);
- angle wrapping to [-pi, pi) (the formulas live in :mod:`practica.geometry`, written once);
- laser beams -> angles and points, using the *original* beam index for the angle so that
  filtering out invalid ranges never shifts an obstacle's bearing.
"""

from __future__ import annotations

import numpy as np

from practica.geometry import wrap_angle as wrap_angle  # re-exported: written once there
from practica.geometry import xyzw_from_yaw, yaw_from_xyzw

from .geometry_msgs import Pose, Quaternion
from .sensor_msgs import LaserScan


def yaw_from_quaternion(q: Quaternion) -> float:
    """Yaw (rad) of a quaternion: the rotation about z, valid for any orientation."""
    return yaw_from_xyzw(q.x, q.y, q.z, q.w)


def quaternion_from_yaw(yaw: float) -> Quaternion:
    """The unit quaternion of a rotation of ``yaw`` radians about z."""
    x, y, z, w = xyzw_from_yaw(yaw)
    return Quaternion(x=x, y=y, z=z, w=w)


def yaw_from_pose(pose: Pose) -> float:
    return yaw_from_quaternion(pose.orientation)


def scan_angles(scan: LaserScan) -> np.ndarray:
    """Angle (rad, sensor frame) of every beam: ``angle_min + i * angle_increment``."""
    n = len(scan.ranges)
    return scan.angle_min + scan.angle_increment * np.arange(n, dtype=np.float64)


def valid_ranges_mask(scan: LaserScan) -> np.ndarray:
    """Beams with a real return: finite and in ``[range_min, range_max)``.

    MVSim reports "no hit" as exactly ``range_max``, so those beams are excluded.
    """
    r = np.asarray(scan.ranges, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(r) & (r >= scan.range_min) & (r < scan.range_max)


def scan_to_points(
    scan: LaserScan,
    *,
    sensor_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    keep_invalid: bool = False,
) -> np.ndarray:
    """Beam end points as an (N, 2) array.

    Points are in the scan's frame, or in the frame where the sensor sits at
    ``sensor_pose = (x, y, yaw)`` (for example the robot's pose in the world frame composed with
    the sensor's mounting pose). Invalid beams are dropped unless ``keep_invalid``, in which case
    they are NaN, so row i always belongs to beam i.
    """
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = scan_angles(scan) + sensor_pose[2]
    pts = np.empty((r.size, 2), dtype=np.float64)
    pts[:, 0] = sensor_pose[0] + r * np.cos(a)
    pts[:, 1] = sensor_pose[1] + r * np.sin(a)
    valid = valid_ranges_mask(scan)
    if keep_invalid:
        pts[~valid] = np.nan
        return pts
    return pts[valid]
