"""A textbook rclpy client of mvsim_node, importing nothing from practica.

Subscribes /laser1 and /base_pose_ground_truth, waits for both, drives forward with
/cmd_vel at 10 Hz for DRIVE seconds, then stops sending (MVSim's 1 s watchdog must stop the
robot), and prints one JSON line per phase with the ground-truth pose:

    python rclpy_mvsim_driver.py [DRIVE_S] [V_MPS] [W_RADPS]
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan


def main() -> None:
    drive_s = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    v = float(sys.argv[2]) if len(sys.argv) > 2 else 0.5
    w = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
    rclpy.init()
    node = rclpy.create_node("reactive_nav")
    state: dict = {"pose": None, "scan": None, "scans": 0}

    def on_pose(m: Odometry) -> None:
        p = m.pose.pose.position
        state["pose"] = (p.x, p.y, m.pose.pose.orientation.z, m.pose.pose.orientation.w,
                         m.twist.twist.linear.x, m.header.frame_id)

    def on_scan(m: LaserScan) -> None:
        state["scan"] = (len(m.ranges), m.header.frame_id, m.range_max)
        state["scans"] += 1

    node.create_subscription(Odometry, "/base_pose_ground_truth", on_pose, 10)
    node.create_subscription(LaserScan, "/laser1", on_scan, 10)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)

    def spin_for(seconds: float, send: bool) -> None:
        end = time.monotonic() + seconds
        next_cmd = time.monotonic()
        while time.monotonic() < end:
            if send and time.monotonic() >= next_cmd:
                t = Twist()
                t.linear.x, t.angular.z = v, w
                cmd.publish(t)
                next_cmd += 0.1
            rclpy.spin_once(node, timeout_sec=0.01)

    def report(phase: str) -> None:
        print(json.dumps({"phase": phase, "pose": state["pose"], "scan": state["scan"],
                          "scans": state["scans"]}), flush=True)

    deadline = time.monotonic() + 20
    while (state["pose"] is None or state["scan"] is None or cmd.get_subscription_count() == 0) \
            and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    spin_for(0.3, send=False)
    report("start")
    spin_for(drive_s, send=True)
    report("driven")
    spin_for(3.0, send=False)  # watchdog fires 1 s after the last command, then the robot brakes
    report("stopped")
    spin_for(1.0, send=False)
    report("still")
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
