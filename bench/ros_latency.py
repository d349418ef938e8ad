"""Scan -> command round trip over real ROS processes, and the cost of practica's conversions.

    python bench/ros_latency.py                 # ROS 2: 1000 scans each of 181 and 1440 rays
    python bench/ros_latency.py --scans 3000 --rays 1440

This process (a practica node on the ros2 backend) publishes a LaserScan on /scan and waits for
the Twist on /cmd_vel that a client process sends back for it; the client is a practica node on
the ros2 backend too (``--client rclpy`` uses the plain rclpy peer of tests/ros2 instead), so
the round trip is what a student's reactive controller sees: two conversions, two DDS hops,
two executor wake-ups. The scan's sequence number rides in ``header.stamp.sec`` and comes back
in ``angular.z``. It runs on a private loopback domain. Target: median under 2 ms.

The ROS 1 part lives behind ``--ros1`` (another engineer's; reported as unavailable if absent).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _private_domain() -> None:
    os.environ.setdefault("ROS_DOMAIN_ID", str(101 + os.getpid() % 100))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def run_client() -> None:
    """The answering node: a student-style practica node on ros2."""
    import practica.node as pn
    from practica.msgs import LaserScan, Twist

    ctx = pn.connect("ros2")
    node = ctx.create_node("bench_client")
    pub = node.create_publisher(Twist, "/cmd_vel", 10)

    def on_scan(scan: LaserScan) -> None:
        cmd = Twist()
        cmd.angular.z = float(scan.header.stamp.sec)
        cmd.linear.x = float(scan.ranges.min()) if scan.ranges.size else 0.0
        pub.publish(cmd)

    node.create_subscription(LaserScan, "/scan", on_scan, 10)
    print("READY", flush=True)
    ctx.spin()


def conversion_costs(repeat: int = 200) -> list[tuple[str, float, float]]:
    """(type, to_ros us, from_ros us) for the message types that matter in the labs."""
    from practica import msgs as M
    from practica.backends.ros2 import conversions as conv

    grid = M.OccupancyGrid(data=np.zeros(2000 * 2000, dtype=np.int8))
    grid.info.width = grid.info.height = 2000
    cases = [
        ("LaserScan 1440 rays", M.LaserScan(ranges=np.ones(1440, np.float32), intensities=np.ones(1440, np.float32))),
        ("OccupancyGrid 2000x2000", grid),
        ("Odometry", M.Odometry(child_frame_id="base_link")),
        ("Twist", M.Twist()),
    ]
    out = []
    for label, msg in cases:
        ros = conv.message_to_ros(msg)
        cls = type(msg)
        n = repeat if msg is not grid else max(repeat // 4, 10)
        t0 = time.perf_counter()
        for _ in range(n):
            conv.message_to_ros(msg)
        t1 = time.perf_counter()
        for _ in range(n):
            conv.message_from_ros(ros, cls)
        t2 = time.perf_counter()
        out.append((label, (t1 - t0) / n * 1e6, (t2 - t1) / n * 1e6))
    return out


def round_trip(rays: int, scans: int, client: str) -> list[float]:
    """Round-trip times (ms) of ``scans`` scans of ``rays`` rays, after a 50-scan warm-up."""
    import practica.node as pn
    from practica.msgs import LaserScan, Twist

    if client == "rclpy":
        argv = [sys.executable, str(ROOT / "tests" / "ros2" / "rclpy_peer.py"), "scan_client"]
    else:
        argv = [sys.executable, __file__, "--client"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    ctx = pn.Context("ros2")
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "READY"
        node = ctx.create_node("bench_scanner")
        pub = node.create_publisher(LaserScan, "/scan", 10)
        last = [-1]

        def on_cmd(cmd: Twist) -> None:
            last[0] = int(cmd.angular.z)

        node.create_subscription(Twist, "/cmd_vel", on_cmd, 10)
        if not ctx.spin_until(lambda: pub.get_subscription_count() > 0 and node.count_publishers("/cmd_vel") > 0, 15):
            raise RuntimeError("the client process never appeared on the graph")
        scan = LaserScan(angle_min=-np.pi / 2, angle_max=np.pi / 2, angle_increment=np.pi / max(rays - 1, 1),
                         range_min=0.02, range_max=30.0, ranges=np.full(rays, 5.0, np.float32))
        # first message can be lost while the reverse path is still matching: retry the warm-up
        seq = 0
        while last[0] < 0:
            seq += 1
            scan.header.stamp.sec = seq
            pub.publish(scan)
            ctx.spin_until(lambda: last[0] >= 0, 0.5)
        times = []
        for i in range(50 + scans):
            seq += 1
            scan.header.stamp.sec = seq
            t0 = time.perf_counter()
            pub.publish(scan)
            if not ctx.spin_until(lambda s=seq: last[0] == s, 2.0):
                raise RuntimeError(f"no answer to scan {seq}")
            if i >= 50:
                times.append((time.perf_counter() - t0) * 1e3)
        return times
    finally:
        ctx.shutdown()
        proc.terminate()
        try:
            proc.wait(timeout=3)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--client", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--scans", type=int, default=1000)
    ap.add_argument("--rays", type=int, nargs="+", default=[181, 1440])
    ap.add_argument("--client-impl", choices=["practica", "rclpy"], default="practica",
                    help="what answers the scans: a practica node (default) or plain rclpy")
    ap.add_argument("--ros1", action="store_true", help="run the ROS 1 benchmark instead")
    args, rest = ap.parse_known_args()
    if rest and not args.ros1:
        ap.error(f"unrecognized arguments: {' '.join(rest)}")
    _private_domain()
    if args.client:
        run_client()
        return 0
    if args.ros1:  # the ROS 1 engineer's sibling script, run as if called directly
        script = Path(__file__).with_name("ros1_latency.py")
        if not script.exists():
            print(f"ROS 1 benchmark not available here ({script})", file=sys.stderr)
            return 2
        return subprocess.call([sys.executable, str(script), *rest])
    try:
        import practica.backends.ros2  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - BackendUnavailableError: print the hint
        print(f"error: {exc}", file=sys.stderr)
        return 2

    print(f"ROS 2 round trip (scan -> {args.client_impl} client -> Twist), {args.scans} scans, "
          f"domain {os.environ['ROS_DOMAIN_ID']}, loopback")
    print(f"{'rays':>6} {'median ms':>10} {'p99 ms':>8} {'max ms':>8}")
    for rays in args.rays:
        t = sorted(round_trip(rays, args.scans, args.client_impl))
        p99 = t[min(len(t) - 1, int(round(0.99 * (len(t) - 1))))]
        print(f"{rays:>6} {statistics.median(t):>10.3f} {p99:>8.3f} {t[-1]:>8.3f}")
    print()
    print(f"{'conversion':<26} {'to_ros us':>10} {'from_ros us':>12}")
    for label, out_us, in_us in conversion_costs():
        print(f"{label:<26} {out_us:>10.1f} {in_us:>12.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
