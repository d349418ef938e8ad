"""rosgraph_msgs: Clock, what a simulator publishes on ``/clock`` for nodes with ``use_sim_time``."""

from __future__ import annotations

from ._base import Message, message, sub
from .builtin_interfaces import Time


@message("rosgraph_msgs/msg/Clock")
class Clock(Message):
    clock: Time = sub(Time)
