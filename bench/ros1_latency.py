"""ROS 1 backend figures: scan -> command round trip over real processes, and conversion cost.

Run with the ROS 1 venv (scripts/setup_ros1.sh):

    .venv-ros1/bin/python bench/ros1_latency.py [--scans 1000] [--rays 181 1440]

It starts a private ``rosmaster --core`` on a free loopback port and a plain rospy echo node
(no practica) that answers each LaserScan with a Twist; practica publishes a scan, spins until
the matching Twist is back, and records the wall time. Both processes and the master are
stopped at the end. Then it times each conversion step per message type: practica -> rospy,
genpy serialise, genpy deserialise, rospy -> practica.
"""

from __future__ import annotations

import argparse
import io
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ECHO_NODE = r"""
import rospy
from geometry_msgs.msg import Twist
from sensor_msgs.msg import LaserScan
rospy.init_node("scan_echo")
pub = rospy.Publisher("/cmd", Twist, queue_size=10, tcp_nodelay=True)
def on_scan(scan):
    cmd = Twist()
    cmd.linear.x = scan.header.stamp.secs      # the tag the sender matches replies on
    cmd.angular.z = min(scan.ranges)          # touch the data, as a reactive controller would
    pub.publish(cmd)
rospy.Subscriber("/scan", LaserScan, on_scan, queue_size=10, tcp_nodelay=True)
print("READY", flush=True)
rospy.spin()
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


def round_trips(ctx, n_scans: int, rays: int) -> list[float]:
    """Seconds from publish(scan) to the callback of the matching reply, one scan in flight."""
    from practica.msgs import LaserScan, Twist

    node = ctx.create_node(f"bench_{rays}")
    replies: list[float] = []
    node.create_subscription(Twist, "/cmd", lambda m: replies.append(m.linear.x), 10)
    pub = node.create_publisher(LaserScan, "/scan", 10)
    if not ctx.spin_until(lambda: pub.get_subscription_count() > 0, 10):
        raise RuntimeError("the echo node never connected")
    ctx.spin_for(0.3)
    scan = LaserScan(angle_min=-np.pi / 2, angle_max=np.pi / 2, angle_increment=np.pi / (rays - 1),
                     range_max=30.0, ranges=np.linspace(0.5, 29.0, rays, dtype=np.float32))
    scan.header.frame_id = "laser1"
    out = []
    for i in range(1, n_scans + 51):  # 50 warm-up scans
        scan.header.stamp.sec = i
        replies.clear()
        t0 = time.perf_counter()
        pub.publish(scan)
        if not ctx.spin_until(lambda i=i: i in replies, 2.0):
            raise RuntimeError(f"no reply to scan {i}")
        if i > 50:
            out.append(time.perf_counter() - t0)
    node.destroy_node()
    return out


def sample_messages() -> dict[str, object]:
    from practica import msgs

    scan = {n: msgs.LaserScan(ranges=np.linspace(0.5, 29, n, dtype=np.float32)) for n in (181, 1440)}
    odom = msgs.Odometry(child_frame_id="base_link")
    odom.header.frame_id = "odom"
    tf = msgs.TFMessage(transforms=[msgs.TransformStamped(child_frame_id="base_link"),
                                    msgs.TransformStamped(child_frame_id="laser1")])
    markers = msgs.MarkerArray(markers=[msgs.Marker(points=[msgs.Point(x=float(i)) for i in range(5)])
                                        for _ in range(5)])
    grid_small = msgs.OccupancyGrid(data=np.zeros(320 * 200, dtype=np.int8))
    grid_small.info.width, grid_small.info.height = 320, 200
    grid_big = msgs.OccupancyGrid(data=np.zeros(1888 * 2738, dtype=np.int8))
    grid_big.info.width, grid_big.info.height = 1888, 2738  # uma_campus
    return {
        "Twist": msgs.Twist(), "Odometry": odom, "LaserScan 181": scan[181], "LaserScan 1440": scan[1440],
        "TFMessage (2)": tf, "MarkerArray (5x5 pts)": markers, "Polygon (4)": msgs.Polygon(
            points=[msgs.Point32(x=1.0)] * 4),
        "OccupancyGrid 320x200": grid_small, "OccupancyGrid 1888x2738": grid_big,
    }


def per_call(fn, budget_s: float = 0.2) -> float:
    fn()
    n, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < budget_s or n < 3:
        fn()
        n += 1
    return elapsed / n


def conversion_table() -> list[tuple[str, float, float, float, float]]:
    from practica.backends.ros1 import conversions as conv

    rows = []
    for label, msg in sample_messages().items():
        to_ros = conv.converter(type(msg)).to_ros
        from_ros = conv.converter(type(msg)).from_ros
        wire = conv.ros_wire_class(type(msg))
        ros_msg = to_ros(msg)

        def ser(r=ros_msg) -> bytes:
            buf = io.BytesIO()
            r.serialize(buf)
            return buf.getvalue()

        data = ser()
        received = wire().deserialize(data)
        rows.append((label, per_call(lambda m=msg, f=to_ros: f(m)), per_call(ser),
                     per_call(lambda d=data, w=wire: w().deserialize(d)),
                     per_call(lambda r=received, f=from_ros: f(r))))
    return rows


def tolist_path(rays: int) -> tuple[float, float]:
    """The plain-genpy alternative for comparison: ranges.tolist() + struct pack/unpack."""
    from sensor_msgs.msg import LaserScan as RosScan

    ranges = np.linspace(0.5, 29, rays, dtype=np.float32)
    plain = RosScan()

    def ser() -> bytes:
        plain.ranges = ranges.tolist()
        buf = io.BytesIO()
        plain.serialize(buf)
        return buf.getvalue()

    data = ser()
    return per_call(ser), per_call(lambda: np.array(RosScan().deserialize(data).ranges, dtype=np.float32))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=1000)
    ap.add_argument("--rays", type=int, nargs="+", default=[181, 1440])
    args = ap.parse_args(argv)

    port = free_port()
    home = tempfile.mkdtemp(prefix="practica-ros1-bench-")
    os.environ.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1", ROS_HOME=home)
    os.environ.pop("ROS_HOSTNAME", None)
    master = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    echo = None
    try:
        import practica

        ctx = practica.connect("ros1", node_name="ros1_bench", master_timeout=15)
        echo = subprocess.Popen([sys.executable, "-c", ECHO_NODE], stdout=subprocess.PIPE, text=True,
                                start_new_session=True)
        if echo.stdout.readline().strip() != "READY":
            raise RuntimeError("the echo node did not start")
        print(f"scan -> Twist round trip, practica (ros1 backend) <-> plain rospy node, {args.scans} scans each")
        print(f"{'rays':>6} {'median ms':>10} {'p99 ms':>8} {'max ms':>8}")
        for rays in args.rays:
            lat = sorted(round_trips(ctx, args.scans, rays))
            p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
            print(f"{rays:>6} {statistics.median(lat) * 1e3:>10.3f} {p99 * 1e3:>8.3f} {lat[-1] * 1e3:>8.3f}")
        ctx.shutdown()
    finally:
        if echo is not None:
            stop(echo)
        stop(master)

    print("\nconversion cost per message (us): practica->rospy, serialise, deserialise, rospy->practica")
    print(f"{'type':<26} {'to_ros1':>9} {'serialise':>10} {'deserial.':>10} {'from_ros1':>10}")
    for label, a, b, c, d in conversion_table():
        print(f"{label:<26} {a * 1e6:>9.1f} {b * 1e6:>10.1f} {c * 1e6:>10.1f} {d * 1e6:>10.1f}")
    print("\nfor comparison, plain genpy with ranges.tolist() (what numpy_msg avoids), us:")
    for rays in args.rays:
        s, d = tolist_path(rays)
        print(f"  LaserScan {rays}: serialise incl. tolist {s * 1e6:.1f}, deserialise + np.array {d * 1e6:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
