"""A whole-node submission in the lab's own style (test data for the grader).

Module-level globals and callbacks, a ``main()`` that calls ``practica.connect()`` and
``create_node`` and spins; no ``create_controller`` and none of the four pure functions. The
grader runs it as it is: its drives, node checks and scenarios earn points, and each pure-piece
check says which function is missing.
"""

import math

import practica
from practica.msgs import LaserScan, Odometry, PoseStamped, Twist, yaw_from_quaternion

KATT = 1.0
KREP = 0.5
INFLUENCE = 1.5
RADIUS = 0.65
LASER_X = 0.5  # the lab robot's laser sits 0.5 m ahead of base_link

pose = None
scan = None
goal = None
reached = False
t_pose = t_scan = -1e9
node = None
pub = None


def now():
    return node.get_clock().now().nanoseconds * 1e-9


def laser_callback(msg):
    global scan, t_scan
    scan, t_scan = msg, now()


def pose_callback(msg):
    global pose, t_pose
    p = msg.pose.pose
    pose, t_pose = (p.position.x, p.position.y, yaw_from_quaternion(p.orientation)), now()


def goal_callback(msg):
    global goal, reached
    if msg.header.frame_id not in ("map", "odom", "world", ""):
        node.get_logger().warn(f"ignoring a goal in {msg.header.frame_id}")
        return
    goal, reached = (msg.pose.position.x, msg.pose.position.y), False


def timer_callback():
    global reached
    cmd = Twist()
    fresh = now() - t_pose < 0.5 and now() - t_scan < 0.5
    if goal is None or reached or pose is None or scan is None or not fresh:
        pub.publish(cmd)
        return
    x, y, th = pose
    ex, ey = goal[0] - x, goal[1] - y
    d = math.hypot(ex, ey)
    if d < 0.2:
        reached = True
        pub.publish(cmd)
        return
    s = KATT if d <= 1.0 else KATT / d
    fx, fy = s * ex, s * ey
    lx, ly = x + LASER_X * math.cos(th), y + LASER_X * math.sin(th)
    best = None
    clusters = []
    last = None
    for i, r in enumerate(scan.ranges):
        if not (math.isfinite(r) and scan.range_min <= r < scan.range_max):
            continue
        a = th + scan.angle_min + i * scan.angle_increment
        px, py = lx + r * math.cos(a), ly + r * math.sin(a)
        if last is None or math.hypot(px - last[0], py - last[1]) > 0.5:
            clusters.append([])
        clusters[-1].append((px, py))
        last = (px, py)
    for c in clusters:
        best = min(c, key=lambda p: math.hypot(x - p[0], y - p[1]))
        dist = math.hypot(x - best[0], y - best[1])
        clear = max(dist - RADIUS, 0.05)
        if clear <= INFLUENCE and dist > 0:
            m = KREP * (1 / clear - 1 / INFLUENCE) / clear**2
            fx += m * (x - best[0]) / dist
            fy += m * (y - best[1]) / dist
    ahead = fx * math.cos(th) + fy * math.sin(th)
    side = -fx * math.sin(th) + fy * math.cos(th)
    cmd.linear.x = min(max(ahead, 0.0), 0.8)
    cmd.angular.z = min(max(1.5 * math.atan2(side, ahead), -1.5), 1.5)
    pub.publish(cmd)


def main():
    global node, pub
    practica.connect()
    node = practica.create_node("motion_command_node")
    pub = node.create_publisher(Twist, "/cmd_vel", 10)
    node.create_subscription(LaserScan, "/laser1", laser_callback, 10)
    node.create_subscription(Odometry, "/base_pose_ground_truth", pose_callback, 10)
    node.create_subscription(PoseStamped, "/goal_pose", goal_callback, 10)
    node.create_timer(0.1, timer_callback)
    practica.spin(node)


if __name__ == "__main__":
    main()
