"""What the grader forwards to a sandboxed child is decoded by a fast path (``decode_trusted``)
that must give exactly what ``decode_msg(..., strict=False)`` gives: the messages of a real run
(scans, poses, transforms, the goal), packed or as plain lists, and the same error for anything
malformed."""

from __future__ import annotations

import json

import numpy as np
import pytest

import practica
from practica.backends.wire import (
    ChannelError,
    decode_msg,
    decode_trusted,
    encode_msg,
    encode_msg_packed,
)
from practica.msgs import REGISTRY, LaserScan, Odometry, PoseStamped, TFMessage, Twist


def _same(a, b) -> None:
    assert type(a) is type(b) and a == b
    for name in a.__dataclass_fields__:
        va, vb = getattr(a, name), getattr(b, name)
        assert type(va) is type(vb), name
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and va.shape == vb.shape, name
        elif hasattr(va, "__dataclass_fields__"):
            _same(va, vb)


def _recorded_messages() -> list:
    """The messages a node on mvsim_slam receives for a second: what the grader forwards."""
    got: list = []
    ctx = practica.connect("sim", world="mvsim_slam", seed=0)
    try:
        node = ctx.create_node("listener")
        for topic, cls in (("/laser1", LaserScan), ("/odom", Odometry), ("/tf", TFMessage)):
            node.create_subscription(cls, topic, got.append, 10)
        ctx.spin_for(1.0)
    finally:
        ctx.shutdown()
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x = 2.5
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.3, -0.2
    return [*got, goal, twist]


def test_the_fast_path_decodes_a_runs_messages_exactly_as_decode_msg():
    msgs = _recorded_messages()
    kinds = {type(m) for m in msgs}
    assert {LaserScan, Odometry, TFMessage} <= kinds, kinds
    for msg in msgs:
        for encode in (encode_msg_packed, encode_msg):
            data = json.loads(json.dumps(encode(msg)))
            fast, slow = decode_trusted(msg.ros2_type(), data), decode_msg(msg.ros2_type(), data, strict=False)
            _same(fast, slow)
            assert fast == msg  # and it is the message that was sent


@pytest.mark.parametrize("data", [
    {"linear": {"x": "fast"}},
    {"linear": {"x": True}},
    {"linear": {"x": 10**400}},
    {"linear": [1, 2, 3]},
    {"linear": {"x": 1.0}, "unknown": 3},
])
def test_anything_unusual_gets_decode_msgs_own_result_or_error(data):
    def outcome(fn):
        try:
            return "ok", fn()
        except ChannelError as exc:
            return "error", str(exc)

    fast = outcome(lambda: decode_trusted("geometry_msgs/msg/Twist", data))
    slow = outcome(lambda: decode_msg("geometry_msgs/msg/Twist", data, strict=False))
    assert fast == slow


def test_every_registered_message_round_trips_through_the_fast_path():
    for type_name, cls in REGISTRY.items():
        msg = cls()
        data = json.loads(json.dumps(encode_msg_packed(msg)))
        _same(decode_trusted(type_name, data), decode_msg(type_name, data, strict=False))
