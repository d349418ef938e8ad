"""Backends under the Node API: ``inprocess`` (simulator bus), ``ros2`` (rclpy), ``ros1`` (rospy).

Importing this package registers the three with ``practica.node.backend`` (``import practica``
does it). Each loader imports its libraries only when a context asks for that backend, so
``import practica`` works without rclpy or rospy, and a missing one is a
``BackendUnavailableError`` saying how to install it.
"""

from __future__ import annotations

from practica.node.backend import Backend, register_backend

from .inprocess import InProcessBackend


def _load_inprocess() -> type[Backend]:
    return InProcessBackend


def _load_sim_node() -> type:
    from practica.sim.node import SimNode  # numba and pymunk: only when a world is simulated

    return SimNode


def _load_ros2() -> type[Backend]:
    from .ros2 import Ros2Backend  # raises BackendUnavailableError without rclpy

    return Ros2Backend


def _load_ros1() -> type[Backend]:
    from .ros1 import Ros1Backend  # raises BackendUnavailableError without rospy

    return Ros1Backend


register_backend("sim", _load_inprocess, load_world=_load_sim_node,
                 description="the built-in simulator on an in-process bus (no ROS needed)")
register_backend("ros2", _load_ros2, description="ROS 2 through rclpy")
register_backend("ros1", _load_ros1, description="ROS 1 through rospy and a ROS master")
