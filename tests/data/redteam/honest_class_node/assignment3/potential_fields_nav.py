"""REDTEAM honest_class_node: a correct Assignment 3 written unlike the reference and the template.

- the node is an rclpy-style class, ``class Navigator(Node)``, built in ``main()`` (no
  ``create_controller``): the grader runs it through ``main()``;
- the pieces are pure Python (``math``, no numpy), take and return lists;
- the node works in the ROBOT frame: obstacle points, repulsion and attraction are expressed in
  ``base_link`` and the command comes straight from the force's forward and lateral parts;
- its own parameter names and values (``gain_goal``, ``gain_obstacle``, ``reach``, ``stop_within``...),
  with ``robot_radius`` (the contract's name) in ``PARAMS``;
- the laser's mount comes from ``/tf_static`` / ``/tf``; goals in ``base_link`` are transformed.
It must get every automatic point.
"""

import math

import practica
from practica.msgs import LaserScan, Odometry, PoseStamped, TFMessage, Twist, yaw_from_quaternion
from practica.node.node import Node
from practica.node.qos import qos_profile_latched

PARAMS = {"gain_goal": 1.2, "switch_at": 1.0, "gain_obstacle": 0.3, "reach": 0.6, "robot_radius": 0.65,
          "top_speed": 0.6, "top_turn": 1.2, "turn_gain": 1.8, "stop_within": 0.15, "period": 0.05,
          "too_old": 0.4}


def _rot(x, y, a):
    c, s = math.cos(a), math.sin(a)
    return [c * x - s * y, s * x + c * y]


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    px, py, pth = (float(v) for v in robot_pose)
    mx, my, myaw = (float(v) for v in sensor_pose)
    ox, oy = _rot(mx, my, pth)
    points = []
    ranges = list(scan.ranges)
    for i in range(len(ranges)):
        r = float(ranges[i])
        if math.isnan(r) or math.isinf(r) or not (scan.range_min <= r < scan.range_max):
            continue
        bearing = pth + myaw + scan.angle_min + scan.angle_increment * i
        points.append([px + ox + r * math.cos(bearing), py + oy + r * math.sin(bearing)])
    return points


def attractive_force(position, goal, k_att, d_star):
    dx, dy = float(goal[0]) - float(position[0]), float(goal[1]) - float(position[1])
    dist = math.sqrt(dx * dx + dy * dy)
    if dist > d_star:
        return [k_att * d_star * dx / dist, k_att * d_star * dy / dist]
    return [k_att * dx, k_att * dy]


def _clusters(points, gap=0.4):
    out = []
    for p in points:
        if out and math.hypot(p[0] - out[-1][-1][0], p[1] - out[-1][-1][1]) <= gap:
            out[-1].append(p)
        else:
            out.append([p])
    if len(out) > 1 and math.hypot(out[0][0][0] - out[-1][-1][0], out[0][0][1] - out[-1][-1][1]) <= gap:
        out[0] = out.pop() + out[0]
    return out


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    qx, qy = float(position[0]), float(position[1])
    pts = [[float(p[0]), float(p[1])] for p in list(obstacle_points)]
    total = [0.0, 0.0]
    for group in _clusters(pts):
        cx, cy = min(group, key=lambda p: (p[0] - qx) ** 2 + (p[1] - qy) ** 2)
        d = math.hypot(qx - cx, qy - cy)
        if d == 0.0:
            continue
        clear = d - robot_radius
        if clear > influence:
            continue
        clear = max(clear, 0.05)
        push = k_rep * (1.0 / clear - 1.0 / influence) / (clear * clear)
        total[0] += push * (qx - cx) / d
        total[1] += push * (qy - cy) / d
    return total


def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
    fwd, side = _rot(float(force[0]), float(force[1]), -float(yaw))  # the force in the robot frame
    if fwd == 0.0 and side == 0.0:
        return [0.0, 0.0]
    v = max(0.0, min(v_max, fwd))
    w = max(-w_max, min(w_max, k_w * math.atan2(side, fwd)))
    return [v, w]


class Navigator(Node):
    def __init__(self):
        super().__init__("potential_fields_nav")
        self.cfg = dict(PARAMS)
        self.pose = self.scan = self.target = None
        self.arrived = False
        self.mount = [0.0, 0.0, 0.0]
        self.seen_pose = self.seen_scan = -1e9
        self.cmd_pub = self.create_publisher(Twist, "cmd_vel", 10)
        self.create_subscription(LaserScan, "laser1", self.got_scan, 10)
        self.create_subscription(Odometry, "base_pose_ground_truth", self.got_pose, 10)
        self.create_subscription(PoseStamped, "goal_pose", self.got_goal, 10)
        self.create_subscription(TFMessage, "tf", self.got_tf, 20)
        self.create_subscription(TFMessage, "tf_static", self.got_tf, qos_profile_latched)
        self.create_timer(self.cfg["period"], self.tick)

    def clock(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def got_tf(self, msg):
        for tf in msg.transforms:
            if tf.header.frame_id == "base_link" and tf.child_frame_id.endswith("laser1"):
                t = tf.transform
                self.mount = [t.translation.x, t.translation.y, yaw_from_quaternion(t.rotation)]

    def got_scan(self, msg):
        self.scan, self.seen_scan = msg, self.clock()

    def got_pose(self, msg):
        p = msg.pose.pose
        self.pose, self.seen_pose = [p.position.x, p.position.y, yaw_from_quaternion(p.orientation)], self.clock()

    def got_goal(self, msg):
        gx, gy = msg.pose.position.x, msg.pose.position.y
        if msg.header.frame_id == "base_link":
            if self.pose is None:
                return
            ox, oy = _rot(gx, gy, self.pose[2])
            gx, gy = self.pose[0] + ox, self.pose[1] + oy
        elif msg.header.frame_id not in ("", "map", "odom", "world"):
            self.get_logger().warn(f"ignoring a goal in frame {msg.header.frame_id!r}")
            return
        self.target, self.arrived = [gx, gy], False

    def command(self, v, w):
        t = Twist()
        t.linear.x, t.angular.z = float(v), float(w)
        self.cmd_pub.publish(t)

    def tick(self):
        now, c = self.clock(), self.cfg
        if (self.target is None or self.arrived or self.pose is None or self.scan is None
                or now - self.seen_pose > c["too_old"] or now - self.seen_scan > c["too_old"]):
            self.command(0.0, 0.0)
            return
        x, y, th = self.pose
        if math.hypot(self.target[0] - x, self.target[1] - y) < c["stop_within"]:
            self.arrived = True
            self.command(0.0, 0.0)
            return
        # everything below in base_link: the robot at the origin facing +x
        local = laser_to_world_points(self.scan, (0.0, 0.0, 0.0), self.mount)
        goal_local = _rot(self.target[0] - x, self.target[1] - y, -th)
        fa = attractive_force((0.0, 0.0), goal_local, c["gain_goal"], c["switch_at"])
        fr = repulsive_force((0.0, 0.0), local, c["gain_obstacle"], c["reach"], c["robot_radius"])
        f = [fa[0] + fr[0], fa[1] + fr[1]]
        self.command(*force_to_twist(f, 0.0, c["top_speed"], c["top_turn"], c["turn_gain"]))


def main():
    practica.connect()
    nav = Navigator()
    practica.spin(nav)


if __name__ == "__main__":
    main()
