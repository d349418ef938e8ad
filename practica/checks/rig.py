"""The fake robot of the node checks: a bare in-process bus where the check plays robot and simulator.

:class:`Harness` publishes a ground-truth pose and laser scans for a pose the check sets, ray-cast
off the segments the check places (with the simulator's own ray caster,
:func:`practica.sim.raycast.cast_segments`), and records every ``cmd_vel`` the node publishes.
Time is simulated, so a few seconds of "driving" cost milliseconds, and the check controls
exactly what the node sees (a rotated robot with a zero twist, scans that stop, a goal in another
frame), which a full simulation cannot stage as precisely.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

import practica
from practica.geometry import compose_pose
from practica.msgs import (
    LaserScan,
    Odometry,
    PoseStamped,
    TFMessage,
    TransformStamped,
    Twist,
    quaternion_from_yaw,
)
from practica.node.qos import qos_profile_latched
from practica.sim.raycast import StaticScene

from .framework import NODE_NAME, close_node, raise_if_failed, start_node

#: where the lab's robot carries its laser (``lab_robot.xml``: 0.5 m ahead of base_link); the harness
#: casts its scans from there and publishes it on TF, so a node that reads the mount is right
LASER_MOUNT = (0.5, 0.0, 0.0)


def scan_from_ranges(ranges: Sequence[float], *, fov: float = math.pi, range_min: float = 0.05,
                     range_max: float = 10.0, frame: str = "laser1") -> LaserScan:
    """A ``LaserScan`` of ``ranges`` spread evenly over ``fov`` (centred ahead), in ``frame``."""
    r = np.asarray(ranges, dtype=np.float32)
    n = len(r)
    scan = LaserScan(angle_min=-fov / 2, angle_max=fov / 2,
                     angle_increment=fov / (n - 1) if n > 1 else 0.0,
                     range_min=range_min, range_max=range_max, scan_time=0.1, ranges=r)
    scan.header.frame_id = frame
    return scan


def cast_scan(pose: Sequence[float], segments: np.ndarray, *, nrays: int = 181,
              fov: float = math.pi, range_max: float = 10.0, scene: StaticScene | None = None) -> np.ndarray:
    """Ranges a laser at ``pose`` (x, y, yaw) would read off segments (M, 4); no hit = range_max.
    ``scene``: the segments already prepared (a harness casts many scans off the same ones)."""
    x, y, th = (float(v) for v in pose)
    angles = th - fov / 2 + fov / (nrays - 1) * np.arange(nrays)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    if scene is None:
        if len(seg) == 0:
            return np.full(nrays, float(range_max))
        scene = StaticScene(segments=seg)
    return scene.cast(x, y, angles, range_max)


class Harness:
    """A bare in-process bus where the check plays the robot and the simulator.

    It publishes ``base_pose_ground_truth`` (50 Hz) and ``laser1`` scans (``scan_hz``) for a pose
    the check sets, ray-cast off ``segments``; it records every ``cmd_vel`` the controller
    publishes. The laser's mount is on TF (``base_link -> laser1``) as MVSim publishes it.
    """

    def __init__(self, module: Any, *, pose: Sequence[float] = (0.0, 0.0, 0.0),
                 segments: np.ndarray | None = None, scan_hz: float | None = 10.0,
                 pose_hz: float | None = 50.0, params: dict[str, Any] | None = None,
                 mount: Sequence[float] = LASER_MOUNT, node_name: str = NODE_NAME):
        self.ctx = practica.Context("sim")
        self.rig = self.ctx.create_node("check_rig")
        self.node = self.ctx.create_node(node_name)
        self.pose = tuple(float(v) for v in pose)
        self.segments = np.zeros((0, 4)) if segments is None else np.asarray(segments, float)
        self._scene = StaticScene(segments=self.segments) if len(self.segments) else None
        self.cmds: list[tuple[float, float, float]] = []
        self._pose_pub = self.rig.create_publisher(Odometry, "base_pose_ground_truth", 10)
        self._scan_pub = self.rig.create_publisher(LaserScan, "laser1", 10)
        self._goal_pub = self.rig.create_publisher(PoseStamped, "goal_pose", 10)
        self.rig.create_subscription(Twist, "cmd_vel", self._on_cmd, 100)
        self.mount = tuple(float(v) for v in mount)
        self.rig.create_publisher(TFMessage, "tf_static", qos_profile_latched).publish(self._mount_tf())
        tf_pub = self.rig.create_publisher(TFMessage, "tf", 10)
        self.rig.create_timer(0.1, lambda: tf_pub.publish(self._mount_tf()))
        self._scan_timer = None
        self._pose_timer = None
        try:
            self.ctrl = start_node(module, self.node, params=params)
        except BaseException:
            self.ctx.shutdown()
            raise
        self.set_rates(scan_hz=scan_hz, pose_hz=pose_hz)

    def _mount_tf(self) -> TFMessage:
        t = TransformStamped(child_frame_id="laser1")
        t.header.frame_id = "base_link"
        t.header.stamp = self.rig.get_clock().now().to_msg()
        t.transform.translation.x, t.transform.translation.y = self.mount[0], self.mount[1]
        t.transform.rotation = quaternion_from_yaw(self.mount[2])
        return TFMessage(transforms=[t])

    def _on_cmd(self, msg: Twist) -> None:
        self.cmds.append((self.ctx.now(), float(msg.linear.x), float(msg.angular.z)))

    def set_rates(self, *, scan_hz: float | None, pose_hz: float | None) -> None:
        """(Re)start the scan and pose publishers; None stops one (data goes stale)."""
        for timer in (self._scan_timer, self._pose_timer):
            if timer is not None:
                self.rig.destroy_timer(timer)
        self._scan_timer = self.rig.create_timer(1.0 / scan_hz, self._publish_scan) if scan_hz else None
        self._pose_timer = self.rig.create_timer(1.0 / pose_hz, self._publish_pose) if pose_hz else None

    def _publish_pose(self) -> None:
        msg = Odometry(child_frame_id="base_link")
        msg.header.frame_id = "odom"
        msg.header.stamp = self.rig.get_clock().now().to_msg()
        msg.pose.pose.position.x, msg.pose.pose.position.y = self.pose[0], self.pose[1]
        msg.pose.pose.orientation = quaternion_from_yaw(self.pose[2])
        self._pose_pub.publish(msg)  # twist left at zero: the heading must come from the quaternion

    def sensor_pose_world(self) -> tuple[float, float, float]:
        """Where the laser is in the world: the robot's pose composed with the mount."""
        return compose_pose(self.pose, self.mount)

    def scan(self) -> LaserScan:
        ranges = cast_scan(self.sensor_pose_world(), self.segments, range_max=10.0, scene=self._scene)
        return scan_from_ranges(ranges, range_max=10.0, range_min=0.02)

    def _publish_scan(self) -> None:
        msg = self.scan()
        msg.header.stamp = self.rig.get_clock().now().to_msg()
        self._scan_pub.publish(msg)

    def send_goal(self, x: float, y: float, frame: str = "map") -> None:
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.header.stamp = self.rig.get_clock().now().to_msg()
        msg.pose.position.x, msg.pose.position.y = float(x), float(y)
        self._goal_pub.publish(msg)

    def run(self, seconds: float) -> list[tuple[float, float, float]]:
        """Spin ``seconds`` of simulated time; the commands published meanwhile (t, v, w)."""
        n = len(self.cmds)
        self.ctx.spin_for(seconds)
        raise_if_failed(self.ctrl)
        return self.cmds[n:]

    def close(self) -> None:
        close_node(getattr(self, "ctrl", None))
        self.ctx.shutdown()


@contextlib.contextmanager
def harness(module: Any, **kw: Any) -> Iterator[Harness]:
    """A :class:`Harness` closed on exit, whatever the check did."""
    h = Harness(module, **kw)
    try:
        yield h
    finally:
        h.close()


__all__ = ["LASER_MOUNT", "Harness", "cast_scan", "harness", "scan_from_ranges"]
