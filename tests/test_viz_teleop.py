"""The teleop panel without a browser: latched buttons, held keys, fixed-rate publishing, saving."""

import matplotlib

matplotlib.use("Agg")
import pytest  # noqa: E402

from practica.msgs import Twist  # noqa: E402
from practica.viz.teleop import STOP_REPEATS, Teleop  # noqa: E402


def test_buttons_latch_and_steer(slam_sim_context):
    tp = Teleop(slam_sim_context, view=False, linear=0.5, angular=0.3)
    assert tp.command() == (0.0, 0.0)
    tp.press("forward")
    assert tp.command() == (0.5, 0.0)
    tp.press("left")
    assert tp.command() == (0.5, 0.3)
    tp.press("right")
    assert tp.command() == (0.5, 0.0)
    tp.press("back")
    assert tp.command() == (-0.5, 0.0)
    tp.press("stop")
    assert tp.command() == (0.0, 0.0)
    with pytest.raises(ValueError):
        tp.press("jump")


def test_keys_act_while_held(slam_sim_context):
    tp = Teleop(slam_sim_context, view=False, linear=1.0, angular=0.5)
    tp.hold("up", True)
    tp.hold("left", True)
    assert tp.command() == (1.0, 0.5)
    tp.hold("up", False)
    tp.hold("left", False)
    assert tp.command() == (0.0, 0.0)


def test_publishes_at_fixed_rate_only_while_active_and_the_robot_moves(slam_sim_context):
    seen = []
    slam_sim_context.create_node("spy").create_subscription(Twist, "/cmd_vel", seen.append, 100)
    tp = Teleop(slam_sim_context, view=False, linear=1.0)
    slam_sim_context.spin_for(1.0)
    assert seen == []  # idle: silent, so scripted drivers are not overridden
    slam_sim_context.spin_until(lambda: tp.tracker.pose is not None, 1.0)
    x0 = tp.tracker.pose[0]
    tp.press("forward")
    slam_sim_context.spin_for(3.0)  # longer than MVSim's 1 s watchdog: it keeps going
    assert 28 <= len(seen) <= 31 and seen[-1].linear.x == 1.0
    assert tp.tracker.pose[0] - x0 > 1.5
    tp.press("stop")
    n = len(seen)
    slam_sim_context.spin_for(2.0)
    assert len(seen) - n == STOP_REPEATS and seen[-1].linear.x == 0.0
    assert "x = " in tp.pose_text()


def test_widget_readout_and_saving(slam_sim_context, tmp_path):
    pytest.importorskip("ipywidgets")
    tp = Teleop(slam_sim_context, outputs=tmp_path, linear=1.0)
    w = tp.widget
    assert "practica-teleop" in w._dom_classes
    tp.press("forward")
    slam_sim_context.spin_for(1.0)
    first = tp._ui["pose"].value
    slam_sim_context.spin_for(1.0)
    assert tp._ui["pose"].value != first and "x = " in first
    assert tp.save_screenshot().name == "screenshot_01.png"
    assert tp.save_trajectory().exists()
    tp.close()


def test_status_says_what_is_sent_from_buttons_and_keys(slam_sim_context):
    pytest.importorskip("ipywidgets")
    tp = Teleop(slam_sim_context, view=False, linear=1.0, angular=0.5)
    status = lambda: tp._ui["status"].value  # noqa: E731
    assert tp.widget is not None  # built
    assert "stopped" in status()
    tp.hold("up", True)                      # arrow keys drive: the status must say so at once
    assert "(keys)" in status() and "linear.x = +1.00" in status() and "/cmd_vel" in status()
    tp.hold("left", True)
    assert "angular.z = +0.50" in status()
    tp.hold("up", False)
    tp.hold("left", False)
    assert "stopped" in status()
    tp.press("forward")
    assert "(buttons)" in status() and "linear.x = +1.00" in status()
    tp._ui["linear"].value = 2.0             # a slider change while driving shows within a tick
    slam_sim_context.spin_for(0.5)
    assert "linear.x = +2.00" in status()


def test_slider_labels_are_whole(slam_sim_context):
    pytest.importorskip("ipywidgets")
    tp = Teleop(slam_sim_context, view=False)
    assert tp.widget is not None  # built
    for key in ("linear", "angular"):
        slider = tp._ui[key]
        assert slider.style.description_width == "initial"  # never cut to "angular r..."
        assert slider.description.startswith(key) and slider.description.endswith("]")
