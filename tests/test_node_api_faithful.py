"""The Node API as rclpy has it, and the one-way layers under it.

- ``create_publisher``/``create_subscription`` require ``qos_profile``, as rclpy does: code that
  leaves it out here would fail under rclpy;
- a mistyped option to ``connect()``/``Context``/``SimNode`` is a TypeError naming the valid ones
  (``connect("sim", worl=...)`` used to return a context with no simulator);
- ``practica.node`` imports neither ``practica.backends`` nor ``practica.sim``: backends register
  themselves, and a new one plugs in without touching the node layer.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import practica
from practica.backends.inprocess import InProcessBackend
from practica.msgs import Twist
from practica.node.backend import register_backend, registered_backends

NODE_DIR = Path(practica.__file__).parent / "node"


def test_qos_profile_is_required_as_in_rclpy(sim_context):
    node = sim_context.create_node("n")
    with pytest.raises(TypeError, match="qos_profile"):
        node.create_publisher(Twist, "cmd_vel")
    with pytest.raises(TypeError, match="qos_profile"):
        node.create_subscription(Twist, "cmd_vel", lambda m: None)
    assert node.create_publisher(Twist, "cmd_vel", 10).qos_profile.depth == 10
    assert node.create_subscription(Twist, "cmd_vel", lambda m: None, qos_profile=5).qos_profile.depth == 5


def test_a_mistyped_connect_option_is_a_type_error_listing_the_valid_ones():
    working = practica.connect("sim")
    with pytest.raises(TypeError) as err:
        practica.connect("sim", worl="mvsim_slam")
    text = str(err.value)
    assert "'worl'" in text and "did you mean 'world'" in text
    for valid in ("world", "seed", "realtime_factor", "publish_tf", "variables"):
        assert valid in text
    assert working.ok() and practica.ok()  # the typo lost nothing: the working context is intact
    practica.shutdown()


def test_simulator_options_need_a_world_and_ros_options_a_ros_backend():
    with pytest.raises(TypeError, match="only apply with world="):
        practica.Context("sim", publish_tf=False)
    with pytest.raises(TypeError, match="domain_id"):
        practica.Context("sim", domain_id=3)  # a ROS 2 option: not valid on sim (lists sim's)
    with pytest.raises(ValueError, match="backend='sim'"):
        practica.Context("ros2", world="mvsim_slam")


def test_simnode_lists_its_valid_options():
    from practica.sim.node import SimNode

    with pytest.raises(TypeError) as err:
        with practica.Context("sim") as c:
            SimNode("mvsim_slam", context=c, sede=1)
    assert "did you mean 'seed'" in str(err.value) and "do_fake_localization" in str(err.value)


def test_node_layer_imports_neither_backends_nor_the_simulator():
    offenders = []
    for path in sorted(NODE_DIR.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            elif isinstance(node, ast.ImportFrom) and node.level >= 2:
                names = [f"practica.{node.module or ''}"]
            offenders += [f"{path.name}:{node.lineno}: {n}" for n in names
                          if n.startswith(("practica.backends", "practica.sim"))]
    assert offenders == []


def test_backends_are_registered_and_a_new_one_plugs_in_without_the_node_layer():
    assert registered_backends()[:3] == ("sim", "ros2", "ros1")

    class LoopbackBackend(InProcessBackend):
        """A backend someone adds from outside: a bus without a simulator."""

        name = "loopback"

        def __init__(self, *, label: str = "x"):
            super().__init__()
            self.label = label

    register_backend("loopback", lambda: LoopbackBackend, description="test backend")
    try:
        with practica.Context("loopback", label="mine") as c:
            assert c.backend.label == "mine" and c.backend_name == "loopback"
            got = []
            node = c.create_node("echo")
            node.create_subscription(Twist, "t", got.append, 10)
            node.create_publisher(Twist, "t", 10).publish(Twist())
            c.spin_once(0.0)
            assert len(got) == 1
        with pytest.raises(TypeError, match="valid options: label"):
            practica.Context("loopback", lable="typo")
        with pytest.raises(ValueError, match="world="):
            practica.Context("loopback", world="mvsim_slam")  # no simulator registered for it
    finally:
        from practica.node import backend as registry

        registry._registry.pop("loopback", None)
    with pytest.raises(ValueError, match="choose one of sim, ros2, ros1"):
        practica.Context("loopback")


def test_graph_after_shutdown_says_so(sim_context):
    sim_context.shutdown()
    with pytest.raises(practica.node.ShutdownError):
        sim_context.graph()
