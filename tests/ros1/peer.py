"""A plain rospy node, written the textbook way, that imports nothing from practica.

The ROS 1 tests and bench/ros1_latency.py run it in a subprocess so that practica talks to a
real, independent ROS 1 process. It prints ``READY`` once its publishers and subscribers exist,
then one line per event on stdout (the parent reads them).

Modes:
    listen TOPIC                  print "twist <linear.x> <angular.z>" per Twist received
    talk N                        publish LaserScan /scan_in and Odometry /odom_in, N each, 20 Hz
    stream                        publish Twist /stream (linear.x = count) at 50 Hz until killed
    latched_sub                   subscribe /map (OccupancyGrid); print "map W H d0 d-1" for the first
    latched_pub                   publish a latched String "hello latched" on /greeting, stay up
    graph                         publish LaserScan /laser1, subscribe Twist /cmd_vel, stay up
    echo                          LaserScan /scan -> Twist /cmd (linear.x = seq-tag ranges[0]) round trip
    drive                         subscribe /laser1 + /base_pose_ground_truth, publish /cmd_vel
"""

from __future__ import annotations

import sys
import time

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String


def say(*words: object) -> None:
    print(*words, flush=True)


def main(argv: list[str]) -> None:
    mode = argv[0]
    rospy.init_node("peer")  # rospy handles Ctrl-C: unregisters, then exits
    if mode == "listen":
        rospy.Subscriber(argv[1], Twist, lambda m: say("twist", m.linear.x, m.angular.z), tcp_nodelay=True)
        say("READY")
        rospy.spin()
    elif mode == "talk":
        n = int(argv[1])
        scan_pub = rospy.Publisher("/scan_in", LaserScan, queue_size=10)
        odom_pub = rospy.Publisher("/odom_in", Odometry, queue_size=10)
        say("READY")
        while scan_pub.get_num_connections() == 0 or odom_pub.get_num_connections() == 0:
            time.sleep(0.02)
        rate = rospy.Rate(20)
        for i in range(n):
            scan = LaserScan()
            scan.header.frame_id = "laser1"
            scan.header.stamp = rospy.Time(100 + i, 250_000_000)
            scan.angle_min, scan.angle_max = -1.5707963, 1.5707963
            scan.angle_increment = 3.1415926 / 180
            scan.range_max = 30.0
            scan.ranges = [0.5 + 0.01 * k + i for k in range(181)]
            scan_pub.publish(scan)
            odom = Odometry()
            odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
            odom.pose.pose.position.x = float(i)
            odom.pose.pose.orientation.w = 1.0
            odom.pose.covariance = [0.1 * k for k in range(36)]
            odom.twist.twist.angular.z = 0.5
            odom_pub.publish(odom)
            rate.sleep()
        say("DONE")
        rospy.spin()
    elif mode == "stream":
        pub = rospy.Publisher("/stream", Twist, queue_size=10)
        say("READY")
        rate, count = rospy.Rate(50), 0
        while not rospy.is_shutdown():
            msg = Twist()
            msg.linear.x = float(count)
            pub.publish(msg)
            count += 1
            rate.sleep()
    elif mode == "latched_sub":
        def on_map(m: OccupancyGrid) -> None:
            say("map", m.info.width, m.info.height, m.data[0], m.data[-1], m.header.frame_id)

        rospy.Subscriber("/map", OccupancyGrid, on_map)
        say("READY")
        rospy.spin()
    elif mode == "latched_pub":
        pub = rospy.Publisher("/greeting", String, queue_size=1, latch=True)
        pub.publish(String(data="hello latched"))
        say("READY")
        rospy.spin()
    elif mode == "graph":
        rospy.Publisher("/laser1", LaserScan, queue_size=1)
        rospy.Subscriber("/cmd_vel", Twist, lambda m: None)
        say("READY")
        rospy.spin()
    elif mode == "echo":
        pub = rospy.Publisher("/cmd", Twist, queue_size=10, tcp_nodelay=True)

        def on_scan(scan: LaserScan) -> None:
            cmd = Twist()
            cmd.linear.x = scan.header.stamp.to_sec()  # the tag the sender uses to match replies
            cmd.angular.z = min(scan.ranges)  # touch the data, as a reactive controller would
            pub.publish(cmd)

        rospy.Subscriber("/scan", LaserScan, on_scan, queue_size=10, tcp_nodelay=True)
        say("READY")
        rospy.spin()
    elif mode == "drive":
        drive(float(argv[1]), float(argv[2]))
    else:
        raise SystemExit(f"unknown mode {mode!r}")


def drive(seconds: float, speed: float) -> None:
    """Command ``speed`` m/s for ``seconds``, then stop publishing and report the pose twice."""
    state: dict[str, object] = {}
    rospy.Subscriber("/laser1", LaserScan, lambda m: state.__setitem__("scan", m))
    rospy.Subscriber("/base_pose_ground_truth", Odometry, lambda m: state.__setitem__("pose", m))
    pub = rospy.Publisher("/cmd_vel", Twist, queue_size=1)
    say("READY")
    deadline = time.time() + 30
    while ("scan" not in state or "pose" not in state) and time.time() < deadline:
        time.sleep(0.05)
    if "scan" not in state or "pose" not in state:
        say("NO_DATA", sorted(state))
        return

    def where() -> str:
        p = state["pose"].pose.pose.position  # type: ignore[attr-defined]
        return f"{p.x:.4f} {p.y:.4f}"

    say("start", where(), len(state["scan"].ranges))  # type: ignore[attr-defined]
    cmd = Twist()
    cmd.linear.x = speed
    end = time.time() + seconds
    while time.time() < end:
        pub.publish(cmd)
        time.sleep(0.05)
    say("commanded", where())
    time.sleep(3.0)  # the 1 s watchdog must stop the robot (slack for a loaded machine)
    say("after_watchdog", where())
    time.sleep(1.0)
    say("later", where())


if __name__ == "__main__":
    main(sys.argv[1:])
