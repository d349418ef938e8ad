"""The demo GIF is readable: a map panel and a to-scale follow view, one frame per recorded step."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from practica.demo import DemoFrame, write_gif  # noqa: E402
from practica.sim.loader import load_world  # noqa: E402
from practica.sim.spec import Pose2D  # noqa: E402
from practica.worlds import resolve_world  # noqa: E402


def test_gif_frames_show_the_robot_to_scale_goal_and_time(tmp_path):
    world = load_world(resolve_world("mvsim_slam"))
    footprint = list(world.vehicles[0].dynamics.chassis.footprint)
    frames = [DemoFrame(t=0.5 * i, trail=np.array([[20.0 + 0.2 * k, 20.0] for k in range(i + 1)]),
                        pose=Pose2D(20.0 + 0.2 * i, 20.0, 0.3 * i),
                        scan_points=np.array([[25.0, 21.0], [25.0, 19.0]]), goal=(45.0, 38.0),
                        forces={"attractive": (1.0, 0.5), "repulsive": (-0.3, 0.0), "total": (0.7, 0.5)},
                        goal_index=0) for i in range(3)]
    path = write_gif(tmp_path / "demo.gif", world, footprint, frames, title="test",
                     waypoints=[(45.0, 38.0), (63.0, 30.0)])
    with Image.open(path) as gif:
        assert gif.size == (800, 384) and gif.n_frames == 3
        gif.seek(2)
        last = np.asarray(gif.convert("RGB"))
    # the follow view (right half) is 14 m wide at ~330 px: the chassis covers many pixels of blue
    right = last[:, 420:]
    blue = (right[..., 2] > 150) & (right[..., 0] < 110) & (right[..., 1] > 90) & (right[..., 1] < 170)
    assert blue.sum() > 150
