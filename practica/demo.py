"""``practica demo``: a robot finds its way through a world by itself, headless, and the run is
saved as pictures.

On ``mvsim_slam`` (the default) it tours waypoints with the improved potential-fields
controller of ``practica.nav``, goals sent on ``/goal_pose`` exactly as RViz's "2D Goal Pose"
would; on other worlds a simple wanderer explores. Both are written like student code: a node
subscribes to the laser and the ground truth and publishes Twist on a timer, through the API
that also runs on ROS. It shows the whole stack working on a machine with no display and no ROS.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import practica
from practica.msgs import LaserScan, Odometry, Twist, scan_to_points


class Wanderer:
    """Drive forward; steer away from the nearest obstacle ahead; back off and turn when blocked."""

    def __init__(self, node, scan_topic: str, gt_topic: str, cmd_topic: str, *, speed: float = 0.8):
        self.node = node
        self.speed = speed
        self.scan: LaserScan | None = None
        self.odom: Odometry | None = None
        self.trail: list[tuple[float, float]] = []
        self.pub = node.create_publisher(Twist, cmd_topic, 10)
        node.create_subscription(LaserScan, scan_topic, self._on_scan, 10)
        node.create_subscription(Odometry, gt_topic, self._on_odom, 10)
        node.create_timer(0.1, self._control)

    def _on_scan(self, msg: LaserScan) -> None:
        self.scan = msg

    def _on_odom(self, msg: Odometry) -> None:
        self.odom = msg
        p = msg.pose.pose.position
        self.trail.append((p.x, p.y))

    def _control(self) -> None:
        cmd = Twist()
        if self.scan is not None:
            r = np.asarray(self.scan.ranges, dtype=float)
            a = self.scan.angle_min + self.scan.angle_increment * np.arange(r.size)
            front = np.abs(a) < math.radians(35)
            nearest = float(r[front].min()) if front.any() else float(r.min())
            left = float(np.mean(r[(a > 0.3) & (a < 1.6)])) if np.any((a > 0.3) & (a < 1.6)) else 0.0
            right = float(np.mean(r[(a < -0.3) & (a > -1.6)])) if np.any((a < -0.3) & (a > -1.6)) else 0.0
            turn = 1.0 if left >= right else -1.0
            if nearest < 1.2:
                cmd.linear.x = -0.1
                cmd.angular.z = 1.2 * turn
            else:
                cmd.linear.x = self.speed * min(1.0, (nearest - 1.0) / 3.0 + 0.3)
                cmd.angular.z = 0.6 * turn * max(0.0, 1.0 - (nearest - 1.2) / 4.0)
        self.pub.publish(cmd)


#: Waypoints around mvsim_slam's room (world frame, m), visited in order by the tour.
SLAM_TOUR = [(45.0, 38.0), (63.0, 30.0), (50.0, 13.0), (32.0, 13.0), (16.0, 30.0), (22.0, 22.0)]


class Tour:
    """Send the next waypoint on ``goal_pose`` when the controller reports the last one reached
    (or after ``patience`` simulated seconds without reaching it)."""

    def __init__(self, node, ctx, waypoints, *, goal_topic: str, patience: float = 45.0):
        from practica.msgs import PoseStamped

        self.ctx, self.waypoints, self.patience = ctx, list(waypoints), patience
        self.pub = node.create_publisher(PoseStamped, goal_topic, 10)
        self.index = -1
        self.sent_at = 0.0
        self.reached = 0
        self._msg = PoseStamped

    def update(self, controller) -> None:
        now = self.ctx.now()
        done = self.index >= 0 and bool(getattr(controller, "reached", False))
        if self.index < 0 or done or now - self.sent_at > self.patience:
            self.reached += int(done)
            if self.index + 1 >= len(self.waypoints):
                return
            self.index += 1
            goal = self._msg()
            goal.header.frame_id = "map"
            goal.header.stamp.sec = int(now)
            goal.pose.position.x, goal.pose.position.y = self.waypoints[self.index]
            self.pub.publish(goal)
            self.sent_at = now

    @property
    def finished(self) -> bool:
        return self.index == len(self.waypoints) - 1 and self.reached == len(self.waypoints)


def run_demo(*, world: str = "mvsim_slam", duration: float = 120.0, output: Path = Path("practica-demo"),
             gif: bool = False, seed: int = 0) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from practica.viz import draw_run

    output.mkdir(parents=True, exist_ok=True)
    ctx = practica.connect("sim", world=world, seed=seed)
    try:
        sim = ctx.sim
        vehicle = next(iter(sim.simulator.vehicles.values()))
        if not vehicle.lasers:
            raise SystemExit(f"world {world!r}: its first vehicle has no laser; pick another world")
        laser = next(iter(vehicle.lasers))
        scan_topic = sim.topic(vehicle.name, laser)
        gt_topic = sim.topic(vehicle.name, "base_pose_ground_truth")
        node = ctx.create_node("demo_wanderer")
        bot = Wanderer(node, scan_topic, gt_topic, sim.topic(vehicle.name, "cmd_vel"))
        tour = controller = None
        if Path(str(world)).name.split(".")[0] == "mvsim_slam":
            from practica.nav import improved

            node.destroy_timer(node.timers[0])  # the wanderer only records; the controller drives
            nav = ctx.create_node("potential_fields_nav")
            controller = improved.create_controller(nav, laser_topic=scan_topic, pose_topic=gt_topic,
                                                    cmd_topic=sim.topic(vehicle.name, "cmd_vel"))
            tour = Tour(nav, ctx, SLAM_TOUR, goal_topic="/goal_pose")
        frames: list[tuple[np.ndarray, object, np.ndarray]] = []
        collided = False
        steps = int(duration / 0.5)
        for _ in range(steps):
            if tour is not None:
                tour.update(controller)
                if tour.finished:
                    break
            ctx.spin_for(0.5)
            collided = collided or vehicle.collided
            if gif and bot.scan is not None:
                frames.append((np.array(bot.trail), vehicle.pose, _world_points(bot.scan, vehicle, laser)))
        pose = vehicle.pose
        pts = _world_points(bot.scan, vehicle, laser) if bot.scan is not None else np.zeros((0, 2))
        fig, ax = plt.subplots(figsize=(9, 6), dpi=110)
        draw_run(ax, sim.world, {vehicle.name: np.array(bot.trail)}, final_poses={vehicle.name: pose},
                 scan_points={vehicle.name: pts}, collided={vehicle.name: collided})
        length = float(np.sum(np.hypot(*np.diff(np.array(bot.trail), axis=0).T))) if len(bot.trail) > 1 else 0.0
        if tour is not None:
            visited = SLAM_TOUR[: tour.index + 1]
            ax.plot(*zip(*visited, strict=True), "*", color="gold", markersize=14, markeredgecolor="k", zorder=7)
            what = f"{tour.reached}/{len(SLAM_TOUR)} waypoints reached by practica.nav.improved"
        else:
            what = "wandering"
        ax.set_title(f"practica demo: {world}, {ctx.now():.0f} s simulated, path {length:.1f} m, {what}"
                     f"{', collided' if collided else ''}")
        png = output / "demo.png"
        fig.savefig(png, bbox_inches="tight")
        plt.close(fig)
        written = [png]
        if gif and frames:
            written.append(_write_gif(output / "demo.gif", sim.world, vehicle.name, frames))
        return written
    finally:
        ctx.shutdown()


def _world_points(scan: LaserScan, vehicle, laser: str) -> np.ndarray:
    p = vehicle.pose
    sp = vehicle.lasers[laser].spec.pose
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    sensor = (p.x + c * sp.x - s * sp.y, p.y + s * sp.x + c * sp.y, p.yaw + sp.yaw)
    return scan_to_points(scan, sensor_pose=sensor)


def _write_gif(path: Path, world, name: str, frames) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    from practica.viz import draw_run

    fig, ax = plt.subplots(figsize=(6, 4), dpi=80)

    def render(i: int):
        ax.clear()
        trail, pose, pts = frames[i]
        draw_run(ax, world, {name: trail}, final_poses={name: pose}, scan_points={name: pts})
        ax.set_title(f"t = {0.5 * (i + 1):.1f} s")

    anim = FuncAnimation(fig, render, frames=len(frames))
    anim.save(path, writer=PillowWriter(fps=8))
    plt.close(fig)
    return path


