"""A correct toy Assignment 4: a clamp and a go-to-goal node."""

import math

import practica
from practica.msgs import Odometry, PoseStamped, Twist, yaw_from_quaternion


def clamp(x, lo, hi):
    return min(max(x, lo), hi)


class GoToGoal:
    def __init__(self, node, pose_topic, goal_topic, cmd_topic):
        self.node, self.pose, self.goal, self.reached = node, None, None, False
        node.create_subscription(Odometry, pose_topic, self.on_pose, 10)
        node.create_subscription(PoseStamped, goal_topic, self.on_goal, 10)
        self.pub = node.create_publisher(Twist, cmd_topic, 10)
        node.create_timer(0.1, self.control)

    def on_pose(self, msg):
        p = msg.pose.pose
        self.pose = (p.position.x, p.position.y, yaw_from_quaternion(p.orientation))

    def on_goal(self, msg):
        self.goal, self.reached = (msg.pose.position.x, msg.pose.position.y), False

    def control(self):
        cmd = Twist()
        if self.pose is not None and self.goal is not None and not self.reached:
            dx, dy = self.goal[0] - self.pose[0], self.goal[1] - self.pose[1]
            if math.hypot(dx, dy) < 0.15:
                self.reached = True
            else:
                err = math.atan2(math.sin(math.atan2(dy, dx) - self.pose[2]), math.cos(math.atan2(dy, dx) - self.pose[2]))
                cmd.angular.z = clamp(2.0 * err, -1.5, 1.5)
                cmd.linear.x = 0.0 if abs(err) > 0.8 else clamp(math.hypot(dx, dy), 0.0, 0.5)
        self.pub.publish(cmd)


def create_controller(node, *, laser_topic="laser1", pose_topic="base_pose_ground_truth", goal_topic="goal_pose",
                      cmd_topic="cmd_vel", params=None):
    return GoToGoal(node, pose_topic, goal_topic, cmd_topic)


def main():
    practica.connect()
    node = practica.create_node("toy_nav")
    create_controller(node)
    practica.spin(node)
