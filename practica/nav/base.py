"""The ROS plumbing every reference controller shares (the contract in docs/controller_contract.md).

:class:`FieldController` subscribes to the laser, the pose and the goal, learns the laser's
mounting pose from TF and the robot's size from ``chassis_polygon`` (both as MVSim publishes
them), and publishes ``cmd_vel`` from a *timer*: a stop while it has no goal, no pose, no scan or
stale data, and a latched stop once the goal is reached. Subclasses only write :meth:`compute`:
the navigation law, from a consistent snapshot of inputs to ``(v, omega)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

import numpy as np

from practica.msgs import (
    LaserScan,
    Odometry,
    Polygon,
    PoseStamped,
    TFMessage,
    Twist,
    yaw_from_quaternion,
)
from practica.node.qos import (
    DurabilityPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from .fields import footprint_radius

#: frames a goal may be given in: MVSim's fake localisation makes map == odom
GOAL_FRAMES = ("map", "odom", "")
QOS_LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)


@dataclass(frozen=True)
class BaseParams:
    """Parameters every controller has. Units: m, s, rad, m/s, rad/s.

    ``robot_radius`` / ``sensor_pose`` of None mean "learn them": the radius of the circle about
    base_link containing ``chassis_polygon``, and the base_link -> laser transform from TF (until
    they arrive, 0.5 m and the identity).
    """

    rate_hz: float = 20.0
    stale_after: float = 0.5
    goal_tolerance: float = 0.25
    v_max: float = 1.0
    w_max: float = 1.5
    robot_radius: float | None = None
    sensor_pose: tuple[float, float, float] | None = None

    @classmethod
    def from_dict(cls, params: dict[str, Any] | None):
        """These defaults updated with ``params``; an unknown key is an error naming the valid ones."""
        base = cls()
        if not params:
            return base
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(params) - names)
        if unknown:
            raise ValueError(f"unknown controller parameter(s) {unknown}; valid: {sorted(names)}")
        return replace(base, **params)


def topic_prefix(topic: str) -> str:
    """``"r1/laser1"`` -> ``"r1/"``: where the vehicle's other MVSim topics live."""
    return topic.rsplit("/", 1)[0] + "/" if "/" in topic.strip("/") else ""


class FieldController:
    """Subscriptions, staleness, goal handling, latched stop and the control timer.

    Attributes for live views and grading (contract): ``last_forces`` (world frame), ``goal``,
    ``reached``; also ``pose`` (x, y, yaw), ``mode`` (a short status string) and ``last_cmd``.
    """

    Params: ClassVar[type[BaseParams]] = BaseParams

    def __init__(self, node, *, laser_topic: str = "laser1", pose_topic: str = "base_pose_ground_truth",
                 goal_topic: str = "goal_pose", cmd_topic: str = "cmd_vel",
                 params: dict[str, Any] | None = None):
        self.node = node
        self.p = self.Params.from_dict(params)
        self.log = node.get_logger()
        self.goal: tuple[float, float] | None = None
        self.reached = False
        self.pose: tuple[float, float, float] | None = None
        self.scan: LaserScan | None = None
        self.mode = "no goal"
        self.last_cmd = (0.0, 0.0)
        self.last_forces: dict[str, tuple[float, float]] = {
            "attractive": (0.0, 0.0), "repulsive": (0.0, 0.0), "total": (0.0, 0.0)}
        self._pose_t = -math.inf
        self._scan_t = -math.inf
        self.robot_radius = 0.5 if self.p.robot_radius is None else float(self.p.robot_radius)
        self.sensor_pose = (0.0, 0.0, 0.0) if self.p.sensor_pose is None else tuple(self.p.sensor_pose)
        prefix = topic_prefix(laser_topic)
        self.cmd_pub = node.create_publisher(Twist, cmd_topic, 10)
        node.create_subscription(LaserScan, laser_topic, self._on_scan, qos_profile_sensor_data)
        node.create_subscription(Odometry, pose_topic, self._on_pose, 10)
        node.create_subscription(PoseStamped, goal_topic, self._on_goal, 10)
        self._tf_sub = None
        self._mounts: dict[str, tuple[float, float, float]] = {}
        if self.p.sensor_pose is None:
            self._tf_sub = node.create_subscription(TFMessage, prefix + "tf", self._on_tf, 100)
        self._poly_sub = None
        self.footprint: np.ndarray | None = None
        if self.p.robot_radius is None:
            self._poly_sub = node.create_subscription(Polygon, prefix + "chassis_polygon", self._on_polygon,
                                                      QOS_LATCHED)
        self.timer = node.create_timer(1.0 / self.p.rate_hz, self._on_timer)

    # --- inputs --------------------------------------------------------------------------------
    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _on_scan(self, msg: LaserScan) -> None:
        self.scan = msg
        self._scan_t = self._now()
        if self._tf_sub is not None:
            self._learn_sensor_pose()
        self.on_scan(msg)

    def on_scan(self, msg: LaserScan) -> None:
        """Hook for subclasses that keep a memory of scans (called on every scan)."""

    def _on_pose(self, msg: Odometry) -> None:
        p = msg.pose.pose
        self.pose = (p.position.x, p.position.y, yaw_from_quaternion(p.orientation))
        self._pose_t = self._now()

    def _on_goal(self, msg: PoseStamped) -> None:
        frame = msg.header.frame_id.lstrip("/")
        if frame not in GOAL_FRAMES:
            self.log.warn(f"ignoring a goal in frame {msg.header.frame_id!r}: give it in 'map' (or 'odom')")
            return
        self.goal = (msg.pose.position.x, msg.pose.position.y)
        self.reached = False
        self.on_goal(self.goal)
        self.log.info(f"new goal ({self.goal[0]:.2f}, {self.goal[1]:.2f})")

    def on_goal(self, goal: tuple[float, float]) -> None:
        """Hook: a new goal arrived (reset per-goal state here)."""

    def _on_tf(self, msg: TFMessage) -> None:
        for tx in msg.transforms:
            if tx.header.frame_id.lstrip("/") == "base_link" and tx.child_frame_id:
                t = tx.transform
                self._mounts[tx.child_frame_id] = (t.translation.x, t.translation.y,
                                                   yaw_from_quaternion(t.rotation))
        self._learn_sensor_pose()

    def _learn_sensor_pose(self) -> None:
        """Once TF has given base_link -> (the scan's frame), use it and stop listening to TF."""
        if self._tf_sub is None or self.scan is None:
            return
        mount = self._mounts.get(self.scan.header.frame_id.lstrip("/"))
        if mount is not None:
            self.sensor_pose = mount
            self.node.destroy_subscription(self._tf_sub)
            self._tf_sub = None

    def _on_polygon(self, msg: Polygon) -> None:
        pts = [(p.x, p.y) for p in msg.points]
        if len(pts) >= 3:
            self.robot_radius = footprint_radius(pts)
            self.footprint = np.asarray(pts, dtype=float)

    # --- output --------------------------------------------------------------------------------
    def _publish(self, v: float, w: float) -> None:
        msg = Twist()
        msg.linear.x, msg.angular.z = float(v), float(w)
        self.last_cmd = (msg.linear.x, msg.angular.z)
        self.cmd_pub.publish(msg)

    def stop(self, why: str) -> None:
        self.mode = why
        self._publish(0.0, 0.0)

    def _on_timer(self) -> None:
        now = self._now()
        if self.goal is None:
            return self.stop("no goal")
        if self.pose is None or self.scan is None:
            return self.stop("waiting for pose and scan")
        if now - self._pose_t > self.p.stale_after or now - self._scan_t > self.p.stale_after:
            return self.stop("stale data")
        if self.reached:
            return self.stop("reached")
        x, y, _ = self.pose
        if math.hypot(self.goal[0] - x, self.goal[1] - y) <= self.p.goal_tolerance:
            self.reached = True
            self.log.info("goal reached")
            return self.stop("reached")
        v, w = self.compute(now)
        self._publish(v, w)

    def compute(self, now: float) -> tuple[float, float]:
        """The navigation law: ``(v, omega)`` from ``self.pose``, ``self.scan``, ``self.goal``."""
        raise NotImplementedError


__all__ = ["BaseParams", "FieldController", "GOAL_FRAMES", "topic_prefix"]


def run_standalone(create_controller) -> None:
    """``main()`` of a controller module: connect to the default backend (PRACTICA_BACKEND, else
    the simulator), wire the controller onto a node named like the lab's, and spin until Ctrl-C."""
    import practica

    ctx = practica.connect()
    node = ctx.create_node("potential_fields_nav")
    create_controller(node)
    try:
        ctx.spin()
    finally:
        ctx.shutdown()
