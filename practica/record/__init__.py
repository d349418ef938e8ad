"""Runs recorded as rosbag2: ``ctx.record("run.mcap", topics=[...])`` on every backend, and
``practica sim WORLD ... --record run.mcap``. The files open in ``ros2 bag info`` / ``ros2 bag
play`` and Foxglove; reading them back needs no ROS either (``rosbags``, ``mcap-ros2-support``).

Needs the ``record`` extra (``pip install -e '.[record]'``: the ``rosbags`` and ``mcap``
packages).
"""

from .recorder import Recorder
from .rosbag2_mcap import Rosbag2McapWriter

__all__ = ["Recorder", "Rosbag2McapWriter"]
