"""The sandbox's one wire module (``practica.backends.wire``): both sides use it, so they agree.

What the grader forwards to a child goes as binary records; they must rebuild exactly the message
the JSON encoding rebuilt (types, dtypes, shapes, values bit for bit), for every registered type
and for the messages of a real run, and fall back to that JSON encoding for anything the binary
one does not hold. The child's side answers in JSON only: a binary frame is refused by the
grader's receive. Arrays keep their kind both ways (the two sides used to disagree: the child
rebuilt integer arrays from the grader, the grader turned the child's into floats). Tags and
limits live in the wire module alone.
"""

from __future__ import annotations

import ast
import json
import math
import socket
import struct

import numpy as np
import pytest

import practica
from practica.backends import wire
from practica.backends.wire import ChannelError
from practica.msgs import (
    REGISTRY,
    LaserScan,
    Odometry,
    PoseStamped,
    TFMessage,
    TransformStamped,
    Twist,
)

from .conftest import PACKAGE_DIR


def _same(a, b, where: str = "msg") -> None:
    """The same message, to the field's type, an array's dtype and shape and its values' bits."""
    assert type(a) is type(b), where
    for name in a.__dataclass_fields__:
        va, vb = getattr(a, name), getattr(b, name)
        at = f"{where}.{name}"
        assert type(va) is type(vb), at
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and va.shape == vb.shape, at
            assert va.tobytes() == vb.tobytes(), at
            assert va.flags.writeable and va.flags.owndata, at  # the decoded one: a subscriber may keep or change it
        elif hasattr(va, "__dataclass_fields__"):
            _same(va, vb, at)
        elif isinstance(va, list):
            assert len(va) == len(vb), at
            for i, (x, y) in enumerate(zip(va, vb, strict=True)):
                _same(x, y, f"{at}[{i}]")
        elif isinstance(va, float) and math.isnan(va):
            assert math.isnan(vb), at
        else:
            assert va == vb, at


def _round_trip(msg):
    """``msg`` as the child gets it: one record, decoded."""
    topics = [["/t", msg.ros2_type()]]
    ((topic, type_name, back),) = list(wire.decode_records(wire.encode_record(0, msg), topics))
    assert (topic, type_name) == ("/t", msg.ros2_type())
    return back


def _as_json_record(msg):
    """What the JSON encoding (the fallback, and the only one before binary records) rebuilds."""
    return wire.decode_trusted(msg.ros2_type(), json.loads(wire.dumps(wire.encode_msg_packed(msg))))


def _run_messages() -> list:
    got: list = []
    ctx = practica.connect("sim", world="mvsim_slam", seed=0)
    try:
        node = ctx.create_node("listener")
        for topic, cls in (("/laser1", LaserScan), ("/base_pose_ground_truth", Odometry), ("/tf", TFMessage)):
            node.create_subscription(cls, topic, got.append, 10)
        ctx.spin_for(1.0)
    finally:
        ctx.shutdown()
    return got


# --------------------------------------------------------------------------------- messages
def test_every_registered_message_has_a_binary_codec_and_round_trips_as_the_json_encoding_did():
    for type_name, cls in REGISTRY.items():
        assert wire.codec(cls) is not None, type_name
        msg = cls()
        record = wire.encode_record(0, msg)
        assert record[2] == wire.BINARY, type_name
        back = _round_trip(msg)
        _same(back, _as_json_record(msg), type_name)
        _same(back, msg, type_name)


def test_a_runs_scans_poses_and_transforms_arrive_bit_for_bit():
    msgs = _run_messages()
    assert {LaserScan, Odometry, TFMessage} <= {type(m) for m in msgs}
    goal = PoseStamped()
    goal.header.frame_id = "map"
    goal.pose.position.x, goal.pose.position.y = 2.5, -1.0
    for msg in [*msgs, goal]:
        _same(_round_trip(msg), msg)
        _same(_round_trip(msg), _as_json_record(msg))


def test_special_values_and_text_survive():
    scan = LaserScan(ranges=np.array([np.nan, np.inf, -0.0, 1e-45, 3.5], dtype=np.float32), range_max=30.0)
    scan.header.frame_id = "läser\u2603 \ud800"  # non-ASCII, and a lone surrogate as JSON carries it
    scan.angle_min = -math.inf
    back = _round_trip(scan)
    _same(back, scan)
    assert math.copysign(1.0, float(back.ranges[2])) == -1.0


def test_a_message_the_binary_encoding_does_not_hold_goes_as_json_and_arrives_as_before():
    odd = []
    m = LaserScan()
    m.ranges = [1.0, 2.0, 3.0]  # a list where an array belongs
    odd.append(m)
    m = LaserScan()
    m.ranges = np.ones((2, 3), dtype=np.float32)  # two-dimensional
    odd.append(m)
    m = Odometry()
    m.pose.covariance = np.zeros(5)  # the wrong size
    odd.append(m)
    m = PoseStamped()
    m.header.frame_id = "x" * 5000  # longer than a message's string may be
    odd.append(m)
    m = Twist()
    m.linear.x = 10**400  # beyond float's range
    odd.append(m)
    m = TFMessage(transforms=[TransformStamped(), "not a transform"])
    odd.append(m)
    for msg in odd:
        record = wire.encode_record(0, msg)
        assert record[2] == wire.JSON, msg
        payload = json.loads(record[7:])

        def outcome(fn):
            try:
                return "ok", fn()
            except (ChannelError, TypeError, ValueError, AttributeError) as exc:
                return "error", type(exc).__name__

        type_name = msg.ros2_type()
        got = outcome(lambda rec=record, t=type_name: list(wire.decode_records(rec, [["/t", t]]))[0][2])
        before = outcome(lambda p=payload, t=type_name: wire.decode_trusted(t, p))
        assert got[0] == before[0], (msg, got, before)
        if got[0] == "ok":
            _same(got[1], before[1])


def test_records_keep_their_order_and_topics():
    a, b, c = Twist(), PoseStamped(), Twist()
    a.linear.x, c.linear.x = 1.0, 3.0
    topics = [["/cmd", "geometry_msgs/msg/Twist"], ["/goal", "geometry_msgs/msg/PoseStamped"]]
    blob = wire.encode_record(0, a) + wire.encode_record(1, b) + wire.encode_record(0, c)
    got = list(wire.decode_records(blob, topics))
    assert [(t, type(m)) for t, _ty, m in got] == [("/cmd", Twist), ("/goal", PoseStamped), ("/cmd", Twist)]
    assert [got[0][2].linear.x, got[2][2].linear.x] == [1.0, 3.0]
    with pytest.raises(ChannelError):
        list(wire.decode_records(blob[:-3], topics))  # truncated
    with pytest.raises(ChannelError):
        list(wire.decode_records(blob, topics[:1]))  # an index beyond the table


# --------------------------------------------------------------------------------- frames
def test_the_graders_receive_refuses_a_binary_frame_and_the_childs_takes_it():
    a, b = socket.socketpair()
    try:
        wire.send_frame(a, {"op": wire.OP_STEP, "t": 5}, wire.encode_record(0, Twist()))
        with pytest.raises(ChannelError, match="binary"):
            wire.recv_frame(b, timeout=5)
        wire.send_frame(a, {"op": wire.OP_STEP, "t": 6}, wire.encode_record(0, Twist()))
        step, records = wire.recv_frame(b, timeout=5, records=True)
        assert step["t"] == 6 and len(list(wire.decode_records(records, [["/cmd", Twist.ros2_type()]]))) == 1
        wire.send_frame(a, {"op": wire.OP_DONE})  # a JSON frame: the child's kind, byte for byte as before
        assert wire.recv_frame(b, timeout=5) == {"op": wire.OP_DONE}
        a.sendall(struct.pack(">I", 3) + b"\x00\x00\x01")  # a malformed binary frame
        with pytest.raises(ChannelError):
            wire.recv_frame(b, timeout=5, records=True)
    finally:
        a.close()
        b.close()


# --------------------------------------------------------------------------------- values
@pytest.mark.parametrize("array", [
    np.array([1, -2, 3], dtype=np.int64),
    np.array([[1, 2], [3, 4]], dtype=np.int32),
    np.array([7, 8], dtype=np.uint16),
    np.array([True, False]),
    np.array([0.5, np.nan, np.inf]),
    np.array([1.5, 2.5], dtype=np.float32),
    np.zeros((0, 2)),
])
def test_arrays_keep_their_kind_and_values_both_ways(array):
    kind = {"b": "b", "i": "i", "u": "i", "f": "f"}[array.dtype.kind]
    for encode in (wire.encode_value, wire.encode_arg):  # the child's answers, the grader's arguments
        back = wire.decode_value(json.loads(wire.dumps(encode(array))))
        assert isinstance(back, np.ndarray) and back.dtype.kind == kind and back.shape == array.shape
        np.testing.assert_array_equal(back, array.astype(back.dtype))


def test_an_unsigned_array_beyond_64_signed_bits_goes_as_floats():
    big = np.array([2**64 - 1, 1], dtype=np.uint64)
    back = wire.decode_value(json.loads(wire.dumps(wire.encode_value(big))))
    assert back.dtype.kind == "f" and back[1] == 1.0


@pytest.mark.parametrize("forged", [
    {"__nd__": [[2], "i", [1.5, 2]]},         # floats in an integer array
    {"__nd__": [[2], "b", [1, 0]]},           # numbers in a boolean array
    {"__nd__": [[2], "i", [2**63, 0]]},       # beyond 64 signed bits
    {"__nd__": [[2], "x", [1, 2]]},           # no such kind
    {"__nd__": [[3], "f", [1.0, 2.0]]},       # shape and data disagree
    {"__nd__": [[1, 1, 1, 1, 1], "f", [1.0]]},  # too many dimensions
])
def test_a_forged_array_is_refused(forged):
    with pytest.raises(ChannelError):
        wire.decode_value(forged)


def test_values_of_every_tag_round_trip():
    msg = Twist()
    msg.angular.z = 0.25
    value = {"a": (1, 2.5, "x", None, True), "b": [np.float32(1.5), np.int64(3)], "m": msg}
    back = wire.decode_value(json.loads(wire.dumps(wire.encode_value(value))))
    assert back["a"] == (1, 2.5, "x", None, True) and back["b"] == [1.5, 3] and back["m"] == msg
    opaque = wire.decode_value(wire.encode_value(object()))
    assert isinstance(opaque, wire.Opaque) and opaque.what == "object"


# --------------------------------------------------------------------------------- one module
def _spelled_protocol(tree: ast.AST) -> list[str]:
    """A module's own spellings of the protocol: tag strings, ``{"op": "..."}`` literals,
    ``MAX_...`` constants assigned at module level, and a frame or record layout of its own (a
    ``struct`` format: the length prefix, a record's head). Docstrings and comments do not count."""
    tags = {"__nd__", "__tuple__", "__dict__", "__msg__", "__repr__", "__packed__"}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for k, v in zip(node.keys, node.values, strict=True):
                if isinstance(k, ast.Constant) and k.value in tags:
                    found.append(k.value)
                if isinstance(k, ast.Constant) and k.value == "op" and isinstance(v, ast.Constant):
                    found.append(f"op={v.value}")
        elif isinstance(node, ast.Compare):
            for c in (node.left, *node.comparators):
                if isinstance(c, ast.Constant) and c.value in tags:
                    found.append(c.value)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and isinstance(node.func.value, ast.Name) and node.func.value.id == "struct"):
            found.append(f"struct.{node.func.attr}")
    for stmt in getattr(tree, "body", []):
        if isinstance(stmt, (ast.Assign, ast.AnnAssign)):
            targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
            # MAX_BATCH_NS is the grader's pacing of its steps, not a limit either side checks
            found += [t.id for t in targets if isinstance(t, ast.Name) and t.id.startswith("MAX_")
                      and t.id != "MAX_BATCH_NS"]
    return found


#: every module that speaks the sandbox's wire, besides the wire itself
WIRE_USERS = ("backends/channel.py", "grading/runs.py",
              *(str(p.relative_to(PACKAGE_DIR)) for p in sorted((PACKAGE_DIR / "grading" / "sandbox").glob("*.py"))))


def test_tags_ops_and_limits_are_spelled_in_the_wire_module_only():
    """The sandbox's protocol lives in one module: no other of its modules spells a tag, an
    operation, a limit or a frame layout of its own (they import them)."""
    assert "grading/sandbox/bridge.py" in WIRE_USERS and "grading/sandbox/_child.py" in WIRE_USERS
    for rel in WIRE_USERS:
        found = _spelled_protocol(ast.parse((PACKAGE_DIR / rel).read_text()))
        assert not found, (rel, found)
    assert _spelled_protocol(ast.parse((PACKAGE_DIR / "backends" / "wire.py").read_text()))  # the check sees them
    from practica.backends import channel
    from practica.grading import runs
    from practica.grading.sandbox import _child, bridge, process, remote

    assert remote.decode_value is wire.decode_value and remote.encode_arg is wire.encode_arg
    assert _child.encode_value is wire.encode_value and _child.decode_value is wire.decode_value
    assert bridge.MAX_SUBSCRIPTIONS is wire.MAX_SUBSCRIPTIONS and _child.MAX_STATE_BYTES is wire.MAX_STATE_BYTES
    assert bridge.encode_record is wire.encode_record and channel.decode_records is wire.decode_records
    assert channel.send_frame is wire.send_frame and process.recv_frame is wire.recv_frame
    assert runs.send_frame is wire.send_frame and runs.recv_frame is wire.recv_frame
    assert process.printable is wire.printable
