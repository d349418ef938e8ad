"""``practica demo``: a robot explores a world by itself, headless, and the run is saved as pictures.

The demo is written exactly like student code: a node subscribes to the laser and the ground
truth and publishes Twist on a timer, through the same API that runs on ROS. It shows the
whole stack working on a machine with no display and no ROS.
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


def run_demo(*, world: str = "mvsim_slam", duration: float = 60.0, output: Path = Path("practica-demo"),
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
        node = ctx.create_node("demo_wanderer")
        bot = Wanderer(node, sim.topic(vehicle.name, laser), sim.topic(vehicle.name, "base_pose_ground_truth"),
                       sim.topic(vehicle.name, "cmd_vel"))
        frames: list[tuple[np.ndarray, object, np.ndarray]] = []
        collided = False
        steps = int(duration / 0.5)
        for _ in range(steps):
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
        ax.set_title(f"practica demo: {world}, {duration:.0f} s simulated, path {length:.1f} m"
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


