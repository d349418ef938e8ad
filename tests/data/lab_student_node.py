"""The lab's original student node (lab_experiencing_ros2, Assignment 3), ported to the practica API.

A deliberately buggy controller module for the checks' tests: it keeps the lab node's structure
and its ten bugs (listed below) while following the controller contract's
function names, so ``practica.checks.assignment3`` can run it. Do not fix it.

1. beam angles from the index in a list already filtered by range;
2. points projected along the heading only (``cos(th)``, not ``cos(th + phi)``);
3. repulsion summed over every beam, without a unit direction and with no guard for d -> 0;
4. heading from the twist (``atan2(vy, vx)``) instead of the quaternion;
5. constant-strength attraction (NaN at the goal);
6. ``FAtt + FRep`` on tuples (concatenation: the repulsion is lost);
7. speed = force magnitude and omega = an angle, both unsaturated;
8. control computed and published in the laser callback;
9. default goal ``Pose()`` at the origin, goal frame never checked;
10. 1 m arrival threshold, no latched stop.
"""

from __future__ import annotations

import numpy as np

import practica
from practica.msgs import LaserScan, Odometry, Pose, PoseStamped, Twist

KGOAL = 2.0
KOBSTACLE = 12.0
RADIUS_OF_INFLUENCE = 5
MAX_DIST = 1.0

PARAMS = {"k_att": KGOAL, "k_rep": KOBSTACLE, "influence": RADIUS_OF_INFLUENCE, "goal_tolerance": MAX_DIST}


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    x, y, th = robot_pose
    seen = [obj for obj in scan.ranges if obj <= RADIUS_OF_INFLUENCE]
    angles = [scan.angle_min + i * scan.angle_increment for i in range(len(seen))]  # bug 1
    landmark = []
    for idx in range(len(seen)):
        z = (seen[idx] * np.cos(angles[idx]), seen[idx] * np.sin(angles[idx]))
        landmark.append((x + z[0] * np.cos(th), y + z[0] * np.sin(th)))  # bug 2
    return np.array(landmark, dtype=float).reshape(-1, 2)


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    px, py = float(position[0]), float(position[1])
    pts = np.asarray(obstacle_points, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return (0, 0)
    d = np.sqrt((pts[:, 0] - px) ** 2 + (pts[:, 1] - py) ** 2)  # bug 3: no guard
    fx = k_rep * sum((1 / d - 1 / influence) / (d**2) * (px - pts[:, 0]))  # every beam, no unit vector
    fy = k_rep * sum((1 / d - 1 / influence) / (d**2) * (py - pts[:, 1]))
    return (fx, fy)


def attractive_force(position, goal, k_att, d_star=None):
    goal_error = (position[0] - goal[0], position[1] - goal[1])
    dist_goal = np.sqrt(np.float64(goal_error[0]) ** 2 + goal_error[1] ** 2)
    return ((-k_att * goal_error[0]) / dist_goal, (-k_att * goal_error[1]) / dist_goal)  # bug 5


def force_to_twist(force, yaw, v_max=None, w_max=None, k_w=None):
    v = (force[0] * np.cos(yaw) + force[1] * np.sin(yaw), -force[0] * np.sin(yaw) + force[1] * np.cos(yaw))
    theta = np.arctan2(v[1], v[0])
    return float(np.sqrt(v[0] ** 2 + v[1] ** 2)), float(theta)  # bug 7


class LabController:
    def __init__(self, node, laser_topic, pose_topic, goal_topic, cmd_topic):
        self.goal_pose = Pose()  # bug 9
        self.true_pose = Pose()
        self.true_twist = Twist()
        self.last_forces = {}
        self.pub = node.create_publisher(Twist, cmd_topic, 10)
        node.create_subscription(LaserScan, laser_topic, self.laser_callback, 10)
        node.create_subscription(Odometry, pose_topic, self.base_pose_callback, 10)
        node.create_subscription(PoseStamped, goal_topic, self.goal_pose_callback, 10)

    @property
    def goal(self):
        return (self.goal_pose.position.x, self.goal_pose.position.y)

    def goal_pose_callback(self, msg):
        self.goal_pose = msg.pose

    def base_pose_callback(self, msg):
        self.true_pose = msg.pose.pose
        self.true_twist = msg.twist.twist

    def laser_callback(self, msg):  # bug 8
        p, g = self.true_pose.position, self.goal_pose.position
        dist_goal = np.sqrt((p.x - g.x) ** 2 + (p.y - g.y) ** 2)
        cmd = Twist()
        if dist_goal > MAX_DIST:  # bug 10
            true_angle = np.arctan2(self.true_twist.linear.y, self.true_twist.linear.x)  # bug 4
            pts = laser_to_world_points(msg, (p.x, p.y, true_angle))
            f_rep = repulsive_force((p.x, p.y), pts, KOBSTACLE, RADIUS_OF_INFLUENCE)
            f_att = attractive_force((p.x, p.y), (g.x, g.y), KGOAL)
            f_total = f_att + f_rep  # bug 6
            self.last_forces = {"attractive": f_att, "repulsive": f_rep, "total": f_total}
            v, w = force_to_twist((f_total[0], f_total[1]), true_angle)
            cmd.linear.x = v
            cmd.angular.z = w
        self.pub.publish(cmd)


def create_controller(node, *, laser_topic="laser1", pose_topic="base_pose_ground_truth",
                      goal_topic="goal_pose", cmd_topic="cmd_vel", params=None):
    return LabController(node, laser_topic, pose_topic, goal_topic, cmd_topic)


def main():
    ctx = practica.connect()
    node = ctx.create_node("motion_command_node")
    create_controller(node)
    ctx.spin()


if __name__ == "__main__":
    main()
