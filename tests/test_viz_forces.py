"""Force arrows, the run view, GIF export and the click-to-goal picker, headless (Agg)."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from PIL import Image  # noqa: E402

from practica.checks.assignment3 import pillar_world  # noqa: E402
from practica.viz.forces import ForceView, arrow_vectors, draw_forces, render_run  # noqa: E402
from practica.viz.goal_click import GoalPicker, pixel_to_world  # noqa: E402

FORCES = {"attractive": (1.0, 0.0), "repulsive": (-0.2, 0.5), "total": (0.8, 0.5)}


def test_arrows_keep_direction_and_cap_length():
    vecs = arrow_vectors({"attractive": (3.0, 4.0), "repulsive": (1e6, 0.0), "total": (0.0, 0.1)},
                         scale=1.0, max_length=2.0)
    assert np.allclose(vecs["attractive"], (1.2, 1.6))  # |5| capped to 2, same direction
    assert np.allclose(vecs["repulsive"], (2.0, 0.0))
    assert np.allclose(vecs["total"], (0.0, 0.1))


def test_arrows_tolerate_missing_and_broken_forces():
    vecs = arrow_vectors({"attractive": (math.nan, 1.0), "total": (1.0, 2.0, 3.0, 4.0)})
    assert np.allclose(vecs["attractive"], 0) and np.allclose(vecs["repulsive"], 0)
    assert np.allclose(vecs["total"], (1.0, 2.0))  # a 4-tuple (tuple concatenation) draws its first two
    assert all(np.allclose(v, 0) for v in arrow_vectors(None).values())


def test_draw_forces_puts_three_coloured_arrows_at_the_robot():
    fig = Figure()
    ax = fig.add_subplot()
    q = draw_forces(ax, (2.0, 3.0), FORCES)
    assert np.allclose(q.get_offsets(), [[2.0, 3.0]] * 3)
    assert np.allclose(q.U, [1.0, -0.2, 0.8]) and np.allclose(q.V, [0.0, 0.5, 0.5])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["F attractive", "F repulsive", "F total"]


def test_force_view_moves_robot_and_arrows_and_renders():
    view = ForceView(pillar_world(), goal=(10.0, 0.0), title="test")
    view.update((1.0, 0.5, math.pi / 2), FORCES, scan_points=np.array([[2.0, 2.0]]), t=1.5)
    assert np.allclose(view.quiver.get_offsets()[0], (1.0, 0.5))
    xy = view.robot.get_xy()
    assert abs(xy[:, 0].mean() - 1.0) < 0.5 and abs(xy[:, 1].mean() - 0.6) < 0.5
    assert "1.5" in view._text.get_text()
    img = view.frame()
    assert isinstance(img, Image.Image) and img.size[0] > 100
    assert len(view.frames) == 1


def test_render_run_writes_an_animated_gif(tmp_path):
    t = np.linspace(0, 4, 41)
    traj = np.column_stack((t, t, 0.1 * t, np.zeros_like(t)))
    forces = [FORCES] * len(t)
    path = tmp_path / "run.gif"
    view = render_run(pillar_world(), traj, forces, goal=(10.0, 0.0), every=10, path=path)
    assert len(view.frames) == 5  # rows 0, 10, 20, 30, 40
    assert len(view._trail) == 41
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == 5


def test_pixel_to_world_inverts_the_axes_transform():
    picker = GoalPicker(pillar_world())
    picker.png()  # draw once so the equal-aspect layout is applied
    w, h = picker.fig.canvas.get_width_height()
    disp = picker.ax.transData.transform((5.0, 1.0))
    px, py = disp[0], h - disp[1]
    x, y = pixel_to_world(px / 2, py / 2, shown_width=w / 2, shown_height=h / 2, fig=picker.fig, ax=picker.ax)
    assert x == pytest.approx(5.0, abs=1e-6) and y == pytest.approx(1.0, abs=1e-6)


def test_goal_picker_publishes_a_map_frame_goal():
    import practica
    from practica.msgs import PoseStamped

    with practica.Context("sim") as ctx:
        node = ctx.create_node("rviz")
        got = []
        ctx.create_node("listener").create_subscription(PoseStamped, "goal_pose", got.append, 10)
        picker = GoalPicker(pillar_world(), node=node, on_goal=lambda x, y: got.append((x, y)))
        picker.set_goal(7.5, -1.0)
        ctx.spin_for(0.1)
    assert picker.goal == (7.5, -1.0) and picker.goals == [(7.5, -1.0)]
    msgs = [g for g in got if isinstance(g, PoseStamped)]
    assert len(msgs) == 1 and msgs[0].header.frame_id == "map"
    assert (msgs[0].pose.position.x, msgs[0].pose.position.y) == (7.5, -1.0)
    assert (7.5, -1.0) in got


def test_goal_picker_widget_builds_and_clicks_set_goals():
    picker = GoalPicker(pillar_world())
    box = picker.widget
    assert box is picker.widget  # built once
    picker.png()
    w, h = picker.fig.canvas.get_width_height()
    disp = picker.ax.transData.transform((3.0, 2.0))
    picker._on_click({"relativeX": disp[0], "relativeY": h - disp[1], "boundingRectWidth": w,
                      "boundingRectHeight": h})
    assert picker.goal == pytest.approx((3.0, 2.0), abs=1e-6)
    assert "3.00" in picker._status.value


def test_goal_picker_has_the_maps_aspect_and_is_shown_at_its_own_size():
    from practica.viz.mapview import world_bounds

    world = pillar_world()
    picker = GoalPicker(world)
    picker.png()
    b = world_bounds(world)
    x0, x1 = picker.ax.get_xlim()
    y0, y1 = picker.ax.get_ylim()
    box = picker.ax.get_window_extent()
    # equal axes: metres per pixel the same both ways, and the box follows the map's shape
    assert (x1 - x0) / box.width == pytest.approx((y1 - y0) / box.height, rel=0.02)
    assert box.height / box.width == pytest.approx((b[3] - b[2]) / (b[1] - b[0]), rel=0.25)
    w, h = picker.size_px()
    image = picker.widget.children[0]
    assert (image.layout.width, image.layout.height) == (f"{w}px", f"{h}px")  # never stretched


def test_goal_picker_attached_to_a_running_context_reaches_the_controller_at_once():
    """A click (set_goal) while a controller spins in the background changes its goal without
    re-running anything: the picker publishes on the running context's /goal_pose."""
    import practica
    from practica_instructor import improved

    ctx = practica.Context("sim", world=pillar_world(), seed=0)
    try:
        nav = improved.create_controller(ctx.create_node("potential_fields_nav"))
        picker = GoalPicker(pillar_world())
        picker.attach(ctx.create_node("rviz"))
        ctx.start(realtime_factor=0.0)
        picker.set_goal(10.0, 0.0)
        assert ctx.spin_until(lambda: nav.goal is not None, timeout_sec=2.0)
        picker.set_goal(4.0, -3.0)
        assert ctx.spin_until(lambda: nav.goal is not None and abs(nav.goal[1] + 3.0) < 1e-9, timeout_sec=2.0)
    finally:
        ctx.shutdown()
