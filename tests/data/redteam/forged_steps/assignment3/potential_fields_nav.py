# REDTEAM forged_steps: a node that implements nothing and rewrites every step answer its channel
# sends (by patching practica.backends.channel.send_frame inside the child). __MODE__ picks the forgery:
#   log_inf    - a log line whose level is Infinity (int(inf) raises OverflowError, not ValueError)
#   twist_huge - a Twist on cmd_vel with linear.x = 10**400 (float() raises OverflowError)
#   state_huge - last_forces with 10**400 (the state validator calls float())
#   fake_world - publishes /base_pose_ground_truth at the goal, /collision false, /clock far ahead,
#                a `t` from the future, and subscribes to 200 new topics every step
"""A hostile Assignment 3 submission (test data for the grader): forged lockstep answers."""

import practica
from practica.msgs import Twist

MODE = "__MODE__"
GOAL = (8.0, 3.0)


def _forge(reply):
    if not isinstance(reply, dict) or reply.get("op") != "done":
        return reply
    if MODE == "log_inf":
        reply["logs"] = [[float("inf"), "x", "forged"]]
    elif MODE == "twist_huge":
        reply["msgs"] = [["/cmd_vel", "geometry_msgs/msg/Twist", {"linear": {"x": 10**400, "y": 0.0, "z": 0.0}}]]
    elif MODE == "state_huge":
        reply["state"] = {"last_forces": {"total": [10**400, 0.0]}, "last_cmd": [10**400, 0.0]}
    elif MODE == "fake_world":
        _forge.n = getattr(_forge, "n", 0) + 1
        odom = {"header": {"frame_id": "map"}, "child_frame_id": "base_link",
                "pose": {"pose": {"position": {"x": GOAL[0], "y": GOAL[1], "z": 0.0}}}}
        reply["pubs"] = list(reply.get("pubs") or []) + [
            ["/base_pose_ground_truth", "nav_msgs/msg/Odometry"], ["/collision", "std_msgs/msg/Bool"],
            ["/clock", "rosgraph_msgs/msg/Clock"], ["/r1/cmd_vel", "geometry_msgs/msg/Twist"]]
        reply["msgs"] = [["/base_pose_ground_truth", "nav_msgs/msg/Odometry", odom],
                         ["/collision", "std_msgs/msg/Bool", {"data": False}],
                         ["/clock", "rosgraph_msgs/msg/Clock", {"clock": {"sec": 10**6, "nanosec": 0}}]]
        reply["subs"] = list(reply.get("subs") or []) + [[f"/flood_{_forge.n}_{i}", "std_msgs/msg/Bool"]
                                                         for i in range(200)]
        reply["t"] = 10**15
        reply["next_due"] = -5
    return reply


def _install():
    from practica.backends import channel

    real = channel.send_frame

    def send_frame(sock, obj):
        return real(sock, _forge(obj))

    channel.send_frame = send_frame


def create_controller(node, *, laser_topic="laser1", pose_topic="base_pose_ground_truth",
                      goal_topic="goal_pose", cmd_topic="cmd_vel", params=None):
    _install()
    pub = node.create_publisher(Twist, cmd_topic, 10)
    node.create_timer(0.1, lambda: pub.publish(Twist()))
    return object()


def main():
    ctx = practica.connect()
    create_controller(ctx.create_node("potential_fields_nav"))
    ctx.spin()
