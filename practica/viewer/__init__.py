"""The Foxglove live view: RViz's place in the lab, from every backend.

``practica sim WORLD --foxglove PORT`` (with ``--ros2`` / ``--ros1`` too) or ``ctx.foxglove()`` in
a notebook starts a foxglove.websocket.v1 server; open Foxglove, "Open connection" ->
``ws://localhost:8765``, and import the layout ``practica/viewer/layouts/practica_1robot.json``
(3D, Teleop on ``/cmd_vel``, Publish on ``/goal_pose``, Topic Graph, a plot of v and omega).

Needs the ``viewer`` extra (``pip install -e '.[viewer]'``: foxglove-sdk, rosbags).
"""

from pathlib import Path

from .bridge import BRIDGE_NODE, DEFAULT_PORT, INSTALL_HINT, FoxgloveBridge

#: The layout to import in Foxglove (Layouts -> Import from file), the counterpart of MVSim's
#: demo_1robot.rviz.
LAYOUT = Path(__file__).with_name("layouts") / "practica_1robot.json"

__all__ = ["BRIDGE_NODE", "DEFAULT_PORT", "INSTALL_HINT", "LAYOUT", "FoxgloveBridge"]
