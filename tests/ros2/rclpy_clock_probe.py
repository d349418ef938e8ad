"""A plain rclpy node (no practica imports) that measures how fast ROS time runs for a node
started with ``--ros-args -p use_sim_time:=true`` against a simulator publishing ``/clock``.

Usage: rclpy_clock_probe.py WALL_SECONDS --ros-args -p use_sim_time:=true

Prints one JSON line: the node's clock and the wall clock read at the start and at the end of
WALL_SECONDS of spinning (both measured here), and, for every /base_pose_ground_truth received,
its header stamp minus the node's clock at receipt (seconds).
"""

import json
import sys
import time

import rclpy
from nav_msgs.msg import Odometry
from rclpy.node import Node


def main() -> None:
    wall_seconds = float(sys.argv[1])
    rclpy.init(args=sys.argv)
    node = Node("clock_probe")
    clock = node.get_clock()
    lags: list[float] = []

    def on_odom(msg: Odometry) -> None:
        now = clock.now().nanoseconds
        if now:  # before the first /clock a use_sim_time node's time is 0
            lags.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 - now * 1e-9)

    node.create_subscription(Odometry, "/base_pose_ground_truth", on_odom, 10)
    use_sim_time = node.get_parameter("use_sim_time").value
    give_up = time.monotonic() + 30.0
    while clock.now().nanoseconds == 0 and time.monotonic() < give_up:  # no /clock yet
        rclpy.spin_once(node, timeout_sec=0.05)
    sim0, wall0 = clock.now().nanoseconds * 1e-9, time.monotonic()
    while time.monotonic() - wall0 < wall_seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
    sim1, wall1 = clock.now().nanoseconds * 1e-9, time.monotonic()
    print(json.dumps({"use_sim_time": use_sim_time, "ros_time_active": clock.ros_time_is_active,
                      "sim": [sim0, sim1], "wall": [wall0, wall1],
                      "wall_epoch": time.time(), "stamp_minus_clock": lags}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
