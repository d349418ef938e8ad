"""The ``ros1`` backend: practica's Node API over real rospy (``practica.connect("ros1")``).

rospy comes from Debian's packages, built for Debian's ``/usr/bin/python3`` (or from a sourced
ROS Noetic install); ``scripts/setup_ros1.sh`` installs them and makes ``.venv-ros1``. ROS 1 and
ROS 2 message modules share names (``geometry_msgs``), so this backend and the ``ros2`` one never
share an interpreter. See ``backend.py`` for how one-node-per-process rospy is mapped onto
practica's many Nodes.
"""

from __future__ import annotations

from practica.node.errors import BackendUnavailableError

INSTALL_HINT = (
    "the ros1 backend needs rospy, which this Python cannot import. Install ROS 1 from Debian:\n"
    "    apt-get install python3-rospy python3-rosmaster python3-rosgraph python3-rosnode "
    "python3-std-msgs python3-geometry-msgs python3-sensor-msgs python3-nav-msgs "
    "python3-visualization-msgs python3-tf2-msgs python3-rosgraph-msgs\n"
    "or run scripts/setup_ros1.sh, which also makes .venv-ros1 (a venv of Debian's /usr/bin/python3 "
    "with --system-site-packages) and installs practica into it; then use .venv-ros1/bin/python. "
    "rospy only works under Debian's /usr/bin/python3 or with a sourced ROS Noetic install, and it "
    "cannot share an interpreter with rclpy (the ros2 backend): ROS 1 and ROS 2 message packages "
    "have the same module names."
)

try:
    import genpy  # noqa: F401
    import rosgraph  # noqa: F401
    import rospy  # noqa: F401
except ImportError as exc:
    raise BackendUnavailableError(f"{INSTALL_HINT}\n(import error: {exc})") from exc

from .backend import MasterUnreachableError, Ros1Backend, master_is_up, wait_for_master  # noqa: E402

__all__ = ["INSTALL_HINT", "MasterUnreachableError", "Ros1Backend", "master_is_up", "wait_for_master"]
