"""A plain rclpy program, the textbook way, importing nothing from practica.

It is the "other process" of the cross-process tests and the latency benchmark: whatever it sees
or sends went through real DDS, so practica's ros2 backend is checked against ROS itself.

    python rclpy_peer.py talk TOPIC KIND [--rate HZ] [--qos reliable|sensor|latched]
    python rclpy_peer.py echo TOPIC KIND [--qos ...] [--count N]
    python rclpy_peer.py scan_client            # answers every /scan with a /cmd_vel Twist

KIND is scan, odom, twist or map. ``echo`` prints one JSON line per message on stdout; every
role prints "READY" once its endpoints exist, then runs until killed.
"""

from __future__ import annotations

import argparse
import json
import sys

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan

TYPES = {"scan": LaserScan, "odom": Odometry, "twist": Twist, "map": OccupancyGrid}


def qos(name: str) -> QoSProfile:
    if name == "sensor":
        return qos_profile_sensor_data
    if name == "latched":
        return QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                          reliability=ReliabilityPolicy.RELIABLE)
    return QoSProfile(depth=10)


def make(kind: str, seq: int):
    """The message number ``seq`` of a kind; values are exact in float32 so tests compare with ==."""
    if kind == "scan":
        m = LaserScan()
        m.header.frame_id = "laser1"
        m.header.stamp.sec, m.header.stamp.nanosec = seq, 500
        m.angle_min, m.angle_max, m.angle_increment = -1.5, 1.5, 0.125
        m.range_min, m.range_max = 0.125, 30.0
        m.ranges = [float(i % 64) * 0.25 for i in range(1440)]
        return m
    if kind == "odom":
        m = Odometry()
        m.header.frame_id, m.child_frame_id = "odom", "base_link"
        m.pose.pose.position.x = float(seq)
        m.pose.pose.orientation.z, m.pose.pose.orientation.w = 0.6, 0.8
        m.twist.twist.linear.x = 0.5
        return m
    if kind == "twist":
        m = Twist()
        m.linear.x, m.angular.z = 0.25, float(seq)
        return m
    m = OccupancyGrid()
    m.header.frame_id = "map"
    m.info.resolution, m.info.width, m.info.height = 0.25, 40, 30
    m.data = [(i % 101) - 1 for i in range(1200)]
    return m


def summary(kind: str, m) -> dict:
    if kind == "scan":
        return {"frame_id": m.header.frame_id, "sec": m.header.stamp.sec, "n": len(m.ranges),
                "sum": float(sum(m.ranges)), "angle_increment": m.angle_increment}
    if kind == "odom":
        return {"frame_id": m.header.frame_id, "child": m.child_frame_id, "x": m.pose.pose.position.x,
                "y": m.pose.pose.position.y, "qz": m.pose.pose.orientation.z, "vx": m.twist.twist.linear.x}
    if kind == "twist":
        return {"vx": m.linear.x, "wz": m.angular.z}
    return {"frame_id": m.header.frame_id, "w": m.info.width, "h": m.info.height,
            "sum": int(sum(m.data)), "n": len(m.data)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("role", choices=["talk", "echo", "scan_client"])
    ap.add_argument("topic", nargs="?", default="/scan")
    ap.add_argument("kind", nargs="?", default="scan", choices=sorted(TYPES))
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--qos", default="reliable", choices=["reliable", "sensor", "latched"])
    ap.add_argument("--count", type=int, default=0)
    args = ap.parse_args()

    rclpy.init()
    node = rclpy.create_node(f"peer_{args.role}")
    if args.role == "talk":
        pub = node.create_publisher(TYPES[args.kind], args.topic, qos(args.qos))
        seq = [0]

        def tick() -> None:
            seq[0] += 1
            pub.publish(make(args.kind, seq[0]))

        if args.qos == "latched":
            tick()
        else:
            node.create_timer(1.0 / args.rate, tick)
    elif args.role == "echo":
        seen = [0]

        def on_msg(m) -> None:
            print(json.dumps(summary(args.kind, m)), flush=True)
            seen[0] += 1
            if args.count and seen[0] >= args.count:
                raise SystemExit(0)

        node.create_subscription(TYPES[args.kind], args.topic, on_msg, qos(args.qos))
    else:
        cmd = node.create_publisher(Twist, "/cmd_vel", 10)

        def on_scan(m: LaserScan) -> None:
            t = Twist()
            t.angular.z = float(m.header.stamp.sec)  # echo the scan's sequence number
            t.linear.x = float(min(m.ranges)) if len(m.ranges) else 0.0
            cmd.publish(t)

        node.create_subscription(LaserScan, "/scan", on_scan, 10)
    print("READY", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, SystemExit, ExternalShutdownException):  # Ctrl-C, --count, SIGTERM
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(0)


if __name__ == "__main__":
    main()
