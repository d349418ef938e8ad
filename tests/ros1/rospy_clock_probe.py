"""A plain rospy node (no practica imports) that measures how fast ROS time runs while
``/use_sim_time`` is true and a simulator publishes ``/clock``.

Usage: rospy_clock_probe.py WALL_SECONDS. Prints one JSON line: rospy's clock and the wall clock
at the start and the end of WALL_SECONDS (both measured here), and for every
/base_pose_ground_truth received its stamp minus rospy's clock at receipt (seconds).
"""

import json
import sys
import time

import rospy
from nav_msgs.msg import Odometry


def main() -> None:
    wall_seconds = float(sys.argv[1])
    rospy.init_node("clock_probe")
    lags: list[float] = []

    def on_odom(m: Odometry) -> None:
        now = rospy.get_rostime()
        if not now.is_zero():  # before the first /clock rospy's time is 0
            lags.append((m.header.stamp - now).to_sec())

    rospy.Subscriber("/base_pose_ground_truth", Odometry, on_odom)
    give_up = time.monotonic() + 30.0
    while rospy.get_rostime().is_zero() and time.monotonic() < give_up:  # no /clock yet
        time.sleep(0.01)
    sim0, wall0 = rospy.get_rostime().to_sec(), time.monotonic()
    time.sleep(wall_seconds)
    sim1, wall1 = rospy.get_rostime().to_sec(), time.monotonic()
    print(json.dumps({"use_sim_time": rospy.get_param("/use_sim_time", False), "sim": [sim0, sim1],
                      "wall": [wall0, wall1], "stamp_minus_clock": lags}), flush=True)
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
