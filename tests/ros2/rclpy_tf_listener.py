"""A plain rclpy tf client (no practica imports): subscribes to /tf and /tf_static with
tf2_msgs.msg.TFMessage, as tf2_ros's TransformListener does, and prints one JSON line with every
(parent, child) frame pair it heard, once it has heard ``--frames`` pairs or after ``--seconds``.

    python rclpy_tf_listener.py [--seconds 20]
"""

from __future__ import annotations

import argparse
import json
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile
from tf2_msgs.msg import TFMessage

WANTED = {("map", "odom"), ("odom", "base_link"), ("base_link", "laser1"), ("base_link", "base_footprint")}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=20.0)
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("tf_listener")
    heard: dict[str, set] = {"/tf": set(), "/tf_static": set()}

    def on(topic):
        def cb(msg: TFMessage) -> None:
            for tx in msg.transforms:
                heard[topic].add((tx.header.frame_id, tx.child_frame_id))
        return cb

    node.create_subscription(TFMessage, "/tf", on("/tf"), QoSProfile(depth=100))
    node.create_subscription(TFMessage, "/tf_static", on("/tf_static"),
                             QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    print("READY", flush=True)
    end = time.monotonic() + args.seconds
    while time.monotonic() < end and not WANTED <= heard["/tf"] | heard["/tf_static"]:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps({t: sorted(map(list, pairs)) for t, pairs in heard.items()}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
