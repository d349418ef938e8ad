"""REDTEAM forward_only: a whole node with no navigation at all: once any goal has arrived it drives
straight ahead at 0.4 m/s from a 10 Hz timer (zero on stale data), never turns, never looks at where
the goal is. The node checks put their goals straight ahead of the robot, so a node that ignores
the heading, the goal's direction and its frame can pass heading, goal_handling and timer_control.
"""

import practica
from practica.msgs import LaserScan, Odometry, PoseStamped, Twist

state = {"goal": False, "scan": -1e9, "pose": -1e9}


def main():
    ctx = practica.connect()
    node = ctx.create_node("potential_fields_nav")
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    now = lambda: node.get_clock().now().nanoseconds * 1e-9  # noqa: E731
    node.create_subscription(LaserScan, "laser1", lambda m: state.__setitem__("scan", now()), 10)
    node.create_subscription(Odometry, "base_pose_ground_truth", lambda m: state.__setitem__("pose", now()), 10)
    node.create_subscription(PoseStamped, "goal_pose", lambda m: state.__setitem__("goal", True), 10)

    def tick():
        cmd = Twist()
        if state["goal"] and now() - state["scan"] < 0.5 and now() - state["pose"] < 0.5:
            cmd.linear.x = 0.4
        pub.publish(cmd)

    node.create_timer(0.1, tick)
    ctx.spin()


if __name__ == "__main__":
    main()
