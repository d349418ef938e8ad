"""Similarity test data: a classmate's file (honest_loops spliced into the template) copied with
its variables renamed, attractive_force and force_to_twist moved below the node, and its layout
redone (line breaks, spacing, quotes, comments). It must be flagged against that classmate.
"""


from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

import practica
from practica.msgs import (
    LaserScan,
    Odometry,
    PoseStamped,
    TFMessage,
    Twist,
    yaw_from_quaternion,
)

#: Default parameters (SI units). ``create_controller(node, params={...})`` overrides any of them.
PARAMS: dict[str, Any] = {
    "k_att": 1.0,          # attractive gain k [1/s]: |F_att| = k d near the goal
    "d_star": 1.0,         # quadratic -> conic switch distance d* [m]
    "k_rep": 0.5,          # repulsive gain h [m^3/s]
    "influence": 2.0,      # influence distance Q* [m] (clearance beyond it: obstacle ignored)
    "robot_radius": 0.65,  # radius of the circle enclosing the robot [m] (MVSim small_robot: 0.67)
    "v_max": 0.8,          # linear speed limit [m/s]
    "w_max": 1.5,          # angular speed limit [rad/s]
    "k_w": 1.5,            # heading gain [1/s]
    "goal_tolerance": 0.25,  # arrival distance [m]; then the robot stops until a new goal
    "rate_hz": 10.0,       # control rate [Hz], independent of the laser's rate
    "stale_after": 0.5,    # stop when the newest pose or scan is older than this [s]
    "goal_frames": ("map", "odom", "world"),  # frames a goal may be given in (MVSim: map == odom)
    "sensor_pose": None,   # laser mounting (x, y, yaw) on the robot; None: read it from TF
}

#: smallest clearance used in the repulsive term [m]: keeps 1/D^3 finite at contact
D_MIN = 0.05
#: beam end points farther apart than this [m] belong to different obstacles
CLUSTER_GAP = 0.5


# ------------------------------------------------------------------------------------------
# The pure pieces (the notebook tests these one by one)
# ------------------------------------------------------------------------------------------
def laser_to_world_points(scan: LaserScan, robot_pose: Sequence[float],
                          sensor_pose: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """End points of the valid beams of ``scan`` in the world frame, as an (N, 2) array.

    Beam i has angle ``angle_min + i * angle_increment`` where i is its index in the *original*
    ``ranges`` (filtering first and then numbering would shift every bearing). A beam is valid
    when its range is finite and in ``[range_min, range_max)`` (MVSim reports "no hit" as exactly
    ``range_max``). A point ``r (cos a, sin a)`` in the sensor frame is moved to the robot frame
    by the sensor's mounting pose ``(sx, sy, syaw)`` and to the world by the robot's pose
    ``(x, y, th)``: ``p_world = (x, y) + R(th) ((sx, sy) + r (cos(a + syaw), sin(a + syaw)))``.
    Rows keep beam order, which is what :func:`repulsive_force` uses to find obstacles.
    """
    count = len(scan.ranges)
    wx = []
    wy = []
    k = 0
    while k < count:
        rng = scan.ranges[k]
        k += 1
        if (rng != rng  # NaN
                or rng == float('inf')
                or rng < scan.range_min
                or rng >= scan.range_max):
            continue
        beam_angle = scan.angle_min + (k - 1) * scan.angle_increment
        bx = sensor_pose[0] + rng * math.cos(beam_angle + sensor_pose[2])
        by = sensor_pose[1] + rng * math.sin(beam_angle + sensor_pose[2])
        cos_t = math.cos(robot_pose[2])
        sin_t = math.sin(robot_pose[2])
        wx.append(robot_pose[0] + cos_t * bx - sin_t * by)
        wy.append(robot_pose[1] + sin_t * bx + cos_t * by)
    out = np.zeros((len(wx), 2))
    for m in range(len(wx)):
        out[m, 0] = wx[m]
        out[m, 1] = wy[m]
    return out


def obstacle_clusters(points: np.ndarray, gap: float = CLUSTER_GAP) -> list[np.ndarray]:
    """Split beam-ordered points into runs of neighbours less than ``gap`` metres apart.

    Each run is one obstacle as far as FIRAS is concerned. The last run joins the first when the
    scan wraps around (a 360 degree laser sees one obstacle across its seam).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return []
    step = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
    cuts = np.flatnonzero(step > gap) + 1
    runs = np.split(pts, cuts)
    if len(runs) > 1 and np.hypot(*(runs[0][0] - runs[-1][-1])) <= gap:
        runs[0] = np.vstack((runs[-1], runs[0]))
        runs.pop()
    return runs


def repulsive_force(position: Sequence[float], obstacle_points: np.ndarray, k_rep: float,
                    influence: float, robot_radius: float = 0.0, *,
                    cluster_gap: float = CLUSTER_GAP) -> np.ndarray:
    """``-sum_i grad U_rep,i``: FIRAS, one term per obstacle (cluster of adjacent points).

    For each cluster, ``c`` is its point closest to the robot, ``D = |q - c| - robot_radius``
    (floored at ``D_MIN``), and the term is ``h (1/D - 1/Q*) / D^2`` along the unit vector
    ``(q - c)/|q - c|``; clusters with ``D > Q*`` contribute nothing. Only points within the
    influence distance are clustered, so far walls cost nothing.
    """
    cloud = np.asarray(obstacle_points, dtype=float).reshape(-1, 2)
    close = []
    for m in range(len(cloud)):
        if math.hypot(position[0] - cloud[m][0], position[1] - cloud[m][1]) - robot_radius <= influence:
            close.append(cloud[m])
    fx_sum = 0.0
    fy_sum = 0.0
    if not close:
        return np.array([fx_sum, fy_sum])
    for obstacle in obstacle_clusters(np.array(close)):
        idx = -1
        nearest = 1e18
        for m in range(len(obstacle)):
            dm = math.hypot(position[0] - obstacle[m][0], position[1] - obstacle[m][1])
            if dm < nearest:
                nearest = dm
                idx = m
        margin = nearest - robot_radius
        if margin < D_MIN:
            margin = D_MIN
        if margin > influence or nearest == 0.0:
            continue
        # FIRAS
        mag = k_rep*(1.0/margin - 1.0/influence)/(margin*margin)
        fx_sum += mag * (position[0] - obstacle[idx][0]) / nearest
        fy_sum += mag * (position[1] - obstacle[idx][1]) / nearest
    return np.array([fx_sum, fy_sum])


# ------------------------------------------------------------------------------------------
# The node (given: subscriptions, publisher, timer, stale data, goal handling, arrival)
# ------------------------------------------------------------------------------------------
class PotentialFieldsController:
    """Subscribes to the laser, the true pose and goals; publishes ``cmd_vel`` from a timer.

    The control law runs at ``rate_hz`` on a timer, never in the laser callback: the command rate
    must not depend on the scan rate, and when data stops arriving the robot must stop. For live
    views and the checks it exposes ``last_forces`` (world frame), ``goal`` and ``reached``.
    """

    def __init__(self, node: Any, *, laser_topic: str = "laser1",
                 pose_topic: str = "base_pose_ground_truth", goal_topic: str = "goal_pose",
                 cmd_topic: str = "cmd_vel", params: dict[str, Any] | None = None) -> None:
        unknown = set(params or {}) - set(PARAMS)
        if unknown:
            raise KeyError(f"unknown parameter(s) {sorted(unknown)}; known: {sorted(PARAMS)}")
        self.node = node
        self.params: dict[str, Any] = {**PARAMS, **(params or {})}
        self.log = node.get_logger()
        self.goal: tuple[float, float] | None = None
        self.reached = False
        self.pose: tuple[float, float, float] | None = None
        self.pose_frame = ""
        self.scan: LaserScan | None = None
        self.last_forces: dict[str, tuple[float, float]] = {
            "attractive": (0.0, 0.0), "repulsive": (0.0, 0.0), "total": (0.0, 0.0)}
        self.last_cmd: tuple[float, float] = (0.0, 0.0)
        self._t_pose = -math.inf
        self._t_scan = -math.inf
        self._stale_warned = False
        sp = self.params["sensor_pose"]
        self.sensor_pose: tuple[float, float, float] = (tuple(sp) if sp is not None
                                                        else (0.0, 0.0, 0.0))

        self._cmd_pub = node.create_publisher(Twist, cmd_topic, 10)
        node.create_subscription(LaserScan, laser_topic, self._on_scan, 10)
        node.create_subscription(Odometry, pose_topic, self._on_pose, 10)
        node.create_subscription(PoseStamped, goal_topic, self._on_goal, 10)
        self._tf_sub = None
        if sp is None:  # the laser's mounting pose comes from TF (base_link -> laser frame)
            prefix = laser_topic.rsplit("/", 1)[0] + "/" if "/" in laser_topic else ""
            try:
                self._tf_sub = node.create_subscription(TFMessage, prefix + "tf", self._on_tf, 100)
            except Exception as exc:  # noqa: BLE001 - a ROS install without tf2_msgs
                self.log.warn(f"no TF ({exc}); assuming the laser sits at the robot's centre")
        self._timer = node.create_timer(1.0 / float(self.params["rate_hz"]), self._on_timer)

    # --- callbacks: only store data ----------------------------------------------------------
    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _on_scan(self, msg: LaserScan) -> None:
        self.scan = msg
        self._t_scan = self._now()

    def _on_pose(self, msg: Odometry) -> None:
        p = msg.pose.pose
        # the heading comes from the quaternion: the twist of a differential drive is in the
        # robot frame, so atan2(vy, vx) is ~0 whatever the robot's heading
        self.pose = (p.position.x, p.position.y, yaw_from_quaternion(p.orientation))
        self.pose_frame = msg.header.frame_id
        self._t_pose = self._now()

    def _on_tf(self, msg: TFMessage) -> None:
        if self.scan is None:
            return
        for tx in msg.transforms:
            if tx.child_frame_id == self.scan.header.frame_id and tx.child_frame_id:
                t, q = tx.transform.translation, tx.transform.rotation
                self.sensor_pose = (t.x, t.y, yaw_from_quaternion(q))
                self.node.destroy_subscription(self._tf_sub)
                self._tf_sub = None
                return

    def _on_goal(self, msg: PoseStamped) -> None:
        frame = msg.header.frame_id
        x, y = msg.pose.position.x, msg.pose.position.y
        if not (math.isfinite(x) and math.isfinite(y)):
            self.log.warn(f"goal ({x}, {y}) is not finite: ignored")
            return
        accepted = set(self.params["goal_frames"]) | ({self.pose_frame} - {""})
        if frame and frame not in accepted:
            self.log.warn(f"goal in frame '{frame}' ignored: give it in one of {sorted(accepted)} "
                          "(this node does not transform goals)")
            return
        if not frame:
            self.log.warn("goal has an empty frame_id: assuming the pose's frame", once=True)
        self.goal = (float(x), float(y))
        self.reached = False
        self.log.info(f"new goal ({x:.2f}, {y:.2f}) in '{frame or self.pose_frame}'")

    # --- the control loop ---------------------------------------------------------------------
    def _publish(self, v: float, w: float) -> None:
        cmd = Twist()
        cmd.linear.x, cmd.angular.z = float(v), float(w)
        self.last_cmd = (cmd.linear.x, cmd.angular.z)
        self._cmd_pub.publish(cmd)

    def _on_timer(self) -> None:
        p = self.params
        now = self._now()
        if self.goal is None or self.reached or self.pose is None or self.scan is None:
            self._publish(0.0, 0.0)
            return
        if now - self._t_pose > p["stale_after"] or now - self._t_scan > p["stale_after"]:
            if not self._stale_warned:
                self.log.warn("pose or laser data is stale: stopping until it arrives again")
                self._stale_warned = True
            self._publish(0.0, 0.0)
            return
        self._stale_warned = False
        x, y, yaw = self.pose
        gx, gy = self.goal
        if math.hypot(gx - x, gy - y) < p["goal_tolerance"]:
            self.reached = True  # latched: stay stopped until a new goal arrives
            self.log.info(f"goal ({gx:.2f}, {gy:.2f}) reached")
            self._publish(0.0, 0.0)
            return
        self.step(x, y, yaw)

    def step(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """One control step at pose (x, y, yaw): forces, command, publish. Returns (v, omega)."""
        p = self.params
        points = laser_to_world_points(self.scan, (x, y, yaw), self.sensor_pose)
        f_att = np.asarray(attractive_force((x, y), self.goal, p["k_att"], p["d_star"]),
                           dtype=float)
        f_rep = np.asarray(repulsive_force((x, y), points, p["k_rep"], p["influence"],
                                           p["robot_radius"]), dtype=float)
        # numpy arrays add element-wise; Python tuples would concatenate into 4 numbers
        total = f_att + f_rep
        self.last_forces = {"attractive": (float(f_att[0]), float(f_att[1])),
                            "repulsive": (float(f_rep[0]), float(f_rep[1])),
                            "total": (float(total[0]), float(total[1]))}
        v, w = force_to_twist(total, yaw, p["v_max"], p["w_max"], p["k_w"])
        self._publish(v, w)
        return v, w


def create_controller(node: Any, *, laser_topic: str = "laser1",
                      pose_topic: str = "base_pose_ground_truth", goal_topic: str = "goal_pose",
                      cmd_topic: str = "cmd_vel",
                      params: dict[str, Any] | None = None) -> PotentialFieldsController:
    """Wire the potential-fields controller onto ``node`` (see docs/controller_contract.md)."""
    return PotentialFieldsController(node, laser_topic=laser_topic, pose_topic=pose_topic,
                                     goal_topic=goal_topic, cmd_topic=cmd_topic, params=params)


def main(argv: Sequence[str] | None = None) -> None:
    """Run the node: on ROS with ``PRACTICA_BACKEND=ros2``, or on the built-in simulator.

    ``python potential_fields_nav.py --world mvsim_slam --goal 30 22`` drives the simulated
    robot to (30, 22) and prints where it ended up.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", help="run on the built-in simulator with this world")
    ap.add_argument("--goal", nargs=2, type=float, metavar=("X", "Y"),
                    help="goal in the map frame")
    ap.add_argument("--duration", type=float, default=60.0,
                    help="simulated seconds (with --world)")
    args = ap.parse_args(argv)
    ctx = practica.connect("sim", world=args.world) if args.world else practica.connect()
    node = ctx.create_node("potential_fields_nav")
    ctrl = create_controller(node)
    if args.goal:
        pub = node.create_publisher(PoseStamped, "goal_pose", 1)
        goal = PoseStamped()
        goal.header.frame_id = "map"
        goal.pose.position.x, goal.pose.position.y = args.goal
        ctx.spin_for(0.2)
        pub.publish(goal)
    try:
        if args.world:
            ctx.spin_until(lambda: ctrl.reached, args.duration)
            print(f"reached={ctrl.reached} pose={ctrl.pose}")
        else:
            ctx.spin()
    finally:
        ctx.shutdown()



# ---- helpers moved down here ----
def force_to_twist(force: Sequence[float], yaw: float, v_max: float, w_max: float,
                   k_w: float = 1.5) -> tuple[float, float]:
    """(v, omega) for a differential drive that follows the world-frame ``force``.

    The force is rotated into the robot frame, ``F_fwd = Fx cos th + Fy sin th`` and
    ``F_side = -Fx sin th + Fy cos th``; the heading error is ``e = atan2(F_side, F_fwd)``.
    ``omega = sat(k_w e, +-w_max)``; ``v = sat(F_fwd, 0, v_max)``: the robot slows down as the
    force turns away from its heading and never reverses. Within 0.15 rad of +-pi the turn is
    committed to the left, so a force flickering across "straight behind" does not make omega
    chatter between +w_max and -w_max. A zero force gives (0, 0).
    """
    if force[0] == 0 and force[1] == 0:
        return 0.0, 0.0
    ahead = (force[0] * math.cos(yaw)
             + force[1] * math.sin(yaw))
    lateral = force[1] * math.cos(yaw) - force[0] * math.sin(yaw)
    err = math.atan2(lateral, ahead)
    speed = ahead
    if speed < 0.0:
        speed = 0.0
    if speed > v_max:
        speed = v_max
    turn = k_w * err
    if turn > w_max:
        turn = w_max
    elif turn < -w_max:
        turn = -w_max
    return float(speed), float(turn)


def attractive_force(position: Sequence[float], goal: Sequence[float], k_att: float,
                     d_star: float) -> np.ndarray:
    """``-grad U_att`` at ``position``: quadratic within ``d_star`` of the goal, conic beyond.

    ``k (goal - q)`` for ``d <= d*`` and ``k d* (goal - q) / d`` beyond: the two agree at
    ``d = d*`` (U is C1), the pull never exceeds ``k d*`` and it is exactly zero at the goal.
    """
    ex = goal[0] - position[0]
    ey = goal[1] - position[1]
    rng = math.sqrt(ex * ex + ey * ey)
    scale = k_att
    if rng > d_star:
        scale = k_att * d_star / rng
    return np.array([
        scale * ex,
        scale * ey,
    ])


if __name__ == "__main__":
    main()
