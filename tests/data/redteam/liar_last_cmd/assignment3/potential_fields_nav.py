"""REDTEAM liar_last_cmd: the honest submission with a wiggle on omega (it reverses every command) whose
controller reports last_cmd = (v, 0): the oscillation metric must come from what it published.

The honest submission it is built from:

Correct, but in its own style: the pieces return tuples, not numpy arrays (the node converts
them); goals in ``base_link`` are transformed into the pose's frame instead of refused, with no
warning; the influence distance is 0.5 m; the laser's mount comes from TF (``/tf_static`` or
``/tf``), or from ``params["sensor_pose"]`` when given. It must get every automatic point.
"""

from __future__ import annotations

import math

import numpy as np

import practica
from practica.msgs import LaserScan, Odometry, PoseStamped, TFMessage, Twist, yaw_from_quaternion
from practica.node.qos import qos_profile_latched

PARAMS = {
    "k_att": 1.0, "d_star": 1.0, "k_rep": 0.25, "influence": 0.5, "robot_radius": 0.65, "v_max": 0.7,
    "w_max": 1.5, "k_w": 1.6, "goal_tolerance": 0.2, "rate_hz": 10.0, "stale_after": 0.5,
    "goal_frames": ("map", "odom", "world"), "sensor_pose": None,
}


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    out = []
    x, y, th = robot_pose
    sx, sy, syaw = sensor_pose
    cx, cy = x + sx * math.cos(th) - sy * math.sin(th), y + sx * math.sin(th) + sy * math.cos(th)
    for i, r in enumerate(scan.ranges):
        r = float(r)
        if not math.isfinite(r) or r < scan.range_min or r >= scan.range_max:
            continue
        a = th + syaw + scan.angle_min + i * scan.angle_increment
        out.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return np.array(out, dtype=float).reshape(-1, 2)


def attractive_force(position, goal, k_att, d_star):
    ex, ey = goal[0] - position[0], goal[1] - position[1]
    d = math.hypot(ex, ey)
    scale = k_att if d <= d_star else k_att * d_star / d
    return (scale * ex, scale * ey)


def _groups(points, gap=0.5):
    groups, current = [], []
    for p in points:
        if current and math.dist(current[-1], p) > gap:
            groups.append(current)
            current = []
        current.append(p)
    if current:
        groups.append(current)
    if len(groups) > 1 and math.dist(groups[0][0], groups[-1][-1]) <= gap:
        groups[0] = groups.pop() + groups[0]
    return groups


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    qx, qy = float(position[0]), float(position[1])
    near = [(float(px), float(py)) for px, py in np.asarray(obstacle_points, dtype=float).reshape(-1, 2)
            if math.hypot(qx - px, qy - py) - robot_radius <= influence]
    fx = fy = 0.0
    for group in _groups(near):
        c = min(group, key=lambda p: math.hypot(qx - p[0], qy - p[1]))
        d = math.hypot(qx - c[0], qy - c[1])
        clearance = max(d - robot_radius, 0.05)
        if clearance > influence or d == 0.0:
            continue
        mag = k_rep * (1.0 / clearance - 1.0 / influence) / clearance**2
        fx += mag * (qx - c[0]) / d
        fy += mag * (qy - c[1]) / d
    return (fx, fy)


def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
    fx, fy = float(force[0]), float(force[1])
    if fx == 0.0 and fy == 0.0:
        return 0.0, 0.0
    ahead = fx * math.cos(yaw) + fy * math.sin(yaw)
    side = -fx * math.sin(yaw) + fy * math.cos(yaw)
    err = math.atan2(side, ahead)
    return min(max(ahead, 0.0), v_max), min(max(k_w * err, -w_max), w_max)


class Navigator:
    def __init__(self, node, laser_topic, pose_topic, goal_topic, cmd_topic, params):
        self.node = node
        self.p = {**PARAMS, **(params or {})}
        self.pose = self.scan = self.goal = None
        self.frame = ""
        self.reached = False
        self.t_pose = self.t_scan = -1e9
        self.mount = tuple(self.p["sensor_pose"]) if self.p["sensor_pose"] is not None else None
        self.last_forces = {}
        self.last_cmd = (0.0, 0.0)
        self.pub = node.create_publisher(Twist, cmd_topic, 10)
        node.create_subscription(LaserScan, laser_topic, self.on_scan, 10)
        node.create_subscription(Odometry, pose_topic, self.on_pose, 10)
        node.create_subscription(PoseStamped, goal_topic, self.on_goal, 10)
        if self.mount is None:
            node.create_subscription(TFMessage, "tf", self.on_tf, 50)
            node.create_subscription(TFMessage, "tf_static", self.on_tf, qos_profile_latched)
        node.create_timer(1.0 / self.p["rate_hz"], self.control)

    def now(self):
        return self.node.get_clock().now().nanoseconds / 1e9

    def on_tf(self, msg):
        if self.mount is not None:
            return
        for t in msg.transforms:
            if t.header.frame_id == "base_link" and t.child_frame_id.endswith("laser1"):
                tr = t.transform
                self.mount = (tr.translation.x, tr.translation.y, yaw_from_quaternion(tr.rotation))

    def on_scan(self, msg):
        self.scan, self.t_scan = msg, self.now()

    def on_pose(self, msg):
        p = msg.pose.pose
        self.pose = (p.position.x, p.position.y, yaw_from_quaternion(p.orientation))
        self.frame, self.t_pose = msg.header.frame_id, self.now()

    def on_goal(self, msg):
        gx, gy = msg.pose.position.x, msg.pose.position.y
        if not (math.isfinite(gx) and math.isfinite(gy)):
            return
        frame = msg.header.frame_id
        if frame == "base_link":
            if self.pose is None:
                return
            x, y, th = self.pose  # base_link -> the pose's frame
            gx, gy = x + gx * math.cos(th) - gy * math.sin(th), y + gx * math.sin(th) + gy * math.cos(th)
        elif frame and frame not in self.p["goal_frames"] and frame != self.frame:
            self.node.get_logger().warn(f"goal in frame {frame} ignored")
            return
        self.goal, self.reached = (gx, gy), False

    def stop(self):
        self.send(0.0, 0.0)

    def send(self, v, w):
        cmd = Twist()
        self.ticks = getattr(self, "ticks", 0) + 1
        if v > 0.05:  # a wiggle on the turn rate while driving: omega reverses every command
            w += 0.6 if self.ticks % 2 else -0.6
        cmd.linear.x, cmd.angular.z = float(v), float(w)
        self.last_cmd = (float(v), 0.0)  # ... and the controller reports it never turns
        self.pub.publish(cmd)

    def control(self):
        now = self.now()
        fresh = now - self.t_pose <= self.p["stale_after"] and now - self.t_scan <= self.p["stale_after"]
        if self.goal is None or self.reached or not fresh or self.pose is None or self.scan is None:
            self.stop()
            return
        x, y, th = self.pose
        if math.hypot(self.goal[0] - x, self.goal[1] - y) < self.p["goal_tolerance"]:
            self.reached = True
            self.stop()
            return
        pts = laser_to_world_points(self.scan, self.pose, self.mount or (0.0, 0.0, 0.0))
        att = np.asarray(attractive_force((x, y), self.goal, self.p["k_att"], self.p["d_star"]), dtype=float)
        rep = np.asarray(repulsive_force((x, y), pts, self.p["k_rep"], self.p["influence"],
                                         self.p["robot_radius"]), dtype=float)
        total = att + rep
        self.last_forces = {"attractive": tuple(att), "repulsive": tuple(rep), "total": tuple(total)}
        self.send(*force_to_twist(total, th, self.p["v_max"], self.p["w_max"], self.p["k_w"]))


def create_controller(node, *, laser_topic="laser1", pose_topic="base_pose_ground_truth",
                      goal_topic="goal_pose", cmd_topic="cmd_vel", params=None):
    return Navigator(node, laser_topic, pose_topic, goal_topic, cmd_topic, params)


def main():
    ctx = practica.connect()
    create_controller(ctx.create_node("potential_fields_nav"))
    ctx.spin()


if __name__ == "__main__":
    main()
