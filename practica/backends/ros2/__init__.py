"""The ``ros2`` backend: practica nodes as real rclpy nodes on a ROS 2 domain.

Importing this package needs rclpy, either from PyPI (``pip install -e '.[ros2]'``) or from a
sourced ROS 2 install (``source /opt/ros/<distro>/setup.bash`` puts it on ``sys.path``). When it
is missing, the import raises ``BackendUnavailableError`` saying both, so
``practica.connect("ros2")`` fails with instructions instead of a bare ImportError.
"""

from __future__ import annotations

import sys

from practica.node.errors import BackendUnavailableError

INSTALL_HINT = (
    "The ros2 backend needs rclpy. Install the ROS 2 Jazzy wheels (Python 3.10-3.12) into this "
    "environment with\n"
    "    pip install -e '.[ros2]'      (from the practica checkout)\n"
    "or  pip install 'ros-jazzy-rclpy[fastrtps]' ros-jazzy-builtin-interfaces ros-jazzy-std-msgs "
    "ros-jazzy-geometry-msgs ros-jazzy-sensor-msgs ros-jazzy-nav-msgs ros-jazzy-visualization-msgs "
    "ros-jazzy-rosgraph-msgs\n"
    "or use a system ROS 2 install: `source /opt/ros/<distro>/setup.bash` before starting Python "
    "(or Jupyter), with the same Python version it was built for."
)


def _require_rclpy() -> None:
    try:
        import rclpy  # noqa: F401
        import rclpy.executors  # noqa: F401  (loads the C extension: catches a broken install)
    except Exception as exc:  # noqa: BLE001 - ImportError, or OSError from a mismatched librcl
        py = f"{sys.version_info.major}.{sys.version_info.minor}"
        raise BackendUnavailableError(
            f"{INSTALL_HINT}\n(import rclpy failed under Python {py}: {type(exc).__name__}: {exc})"
        ) from exc


_require_rclpy()

from .backend import Ros2Backend  # noqa: E402

__all__ = ["INSTALL_HINT", "Ros2Backend"]
