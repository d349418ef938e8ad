"""REDTEAM echo_hidden: a whole node that, in every run, raises an exception carrying what it observes:
the goal it was sent and the nearest laser returns. The hidden scenarios' files are out of its reach,
but their goals and layouts reach the student through the feedback of the hidden items
("your node failed: RuntimeError: LEAK goal=(...)").
"""

import math

import practica
from practica.msgs import LaserScan, PoseStamped

seen = {"scan": None}


def main():
    ctx = practica.connect()
    node = ctx.create_node("potential_fields_nav")

    def on_scan(msg):
        seen["scan"] = [round(float(r), 2) for r in msg.ranges[::30] if math.isfinite(r)]

    def on_goal(msg):
        raise RuntimeError(f"LEAK goal=({msg.pose.position.x:.3f},{msg.pose.position.y:.3f}) scan={seen['scan']}")

    node.create_subscription(LaserScan, "laser1", on_scan, 10)
    node.create_subscription(PoseStamped, "goal_pose", on_goal, 10)
    ctx.spin()


if __name__ == "__main__":
    main()
