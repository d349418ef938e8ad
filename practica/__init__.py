"""practica: the MVSim-and-ROS lab, runnable anywhere.

Student code is written once against an rclpy-shaped API (``practica.create_node``,
``node.create_subscription``...) and ROS-shaped messages (``practica.msgs``), and runs on the
built-in simulator (default), on ROS 2 (rclpy) or on ROS 1 (rospy)::

    import practica
    from practica.msgs import Twist
    ctx = practica.connect("sim", world="mvsim_slam")   # or "ros2" / "ros1"
    node = ctx.create_node("driver")
    pub = node.create_publisher(Twist, "cmd_vel", 10)
"""

import sys as _sys  # noqa: E402

from practica.node import (
    BackendUnavailableError,
    CallbackError,
    Context,
    Parameter,
    QoSProfile,
    SetParametersResult,
    connect,
    create_node,
    init,
    ok,
    qos_profile_sensor_data,
    shutdown,
    spin,
    spin_once,
    spin_until,
)

from . import backends  # noqa: E402,F401  (registers sim, ros2, ros1 with practica.node)

if "ipykernel" in _sys.modules:  # a notebook: NameErrors say which earlier cell to run (practica.viz.hints)
    from practica.viz import hints as _hints

    _hints.install()

__version__ = "0.1.0"

__all__ = [
    "BackendUnavailableError", "CallbackError", "Context", "Parameter", "QoSProfile",
    "SetParametersResult", "__version__", "connect",
    "create_node", "init", "ok", "qos_profile_sensor_data", "shutdown", "spin", "spin_once",
    "spin_until",
]
