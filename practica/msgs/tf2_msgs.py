"""tf2_msgs: TFMessage, the payload of /tf and /tf_static."""

from __future__ import annotations

from ._base import Message, message, seq


@message("tf2_msgs/msg/TFMessage")
class TFMessage(Message):
    transforms: list = seq()  # list[TransformStamped]
