"""practica <-> rospy conversions: every type round-trips through real genpy serialisation."""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pytest

from practica.node.errors import BackendUnavailableError

try:
    from practica.backends.ros1 import conversions as conv
except BackendUnavailableError as exc:  # e.g. collected by the main .venv, which has rclpy
    pytest.skip(str(exc), allow_module_level=True)

from practica import msgs
from practica.msgs import REGISTRY

pytestmark = pytest.mark.ros1

_SCALARS = {
    "float64": 1.25, "float32": 0.5, "int32": -7, "uint32": 7, "int8": -3, "uint8": 3,
    "int16": -5, "uint16": 5, "int64": -9, "uint64": 9, "bool": True, "string": "abc",
}
_ARRAYS = {"float32": np.float32, "float64": np.float64, "int8": np.int8}


def filled(msg_type: type, depth: int = 0):
    """An instance with a non-default value in every field, driven by the ROS 1 slot types."""
    ros_cls = conv.ros_message_class(msg_type)
    types = dict(zip(ros_cls.__slots__, ros_cls._slot_types, strict=True))
    values = {}
    for f in dataclasses.fields(msg_type):
        t = types[f.name]
        if t == "time":
            values[f.name] = msgs.Time(sec=12, nanosec=345_000_678)
        elif t == "duration":
            values[f.name] = msgs.Duration(sec=1, nanosec=2)
        elif t in _SCALARS:
            values[f.name] = _SCALARS[t]
        elif "[" in t:
            base, size = t[:-1].split("[")
            if base in _ARRAYS:
                n = int(size) if size else 5
                values[f.name] = (np.arange(n) % 100 * (0.5 if base != "int8" else 1) - 1).astype(_ARRAYS[base])
            else:
                elem = msgs.message_type(base)
                values[f.name] = [filled(elem, depth + 1) for _ in range(2 if depth < 2 else 0)]
        else:
            values[f.name] = filled(msgs.message_type(t), depth + 1)
    return msg_type(**values)


def wire_round_trip(msg):
    """practica -> rospy -> bytes (genpy) -> rospy -> practica."""
    ros_msg = conv.message_to_ros(msg)
    buf = io.BytesIO()
    ros_msg.serialize(buf)
    received = conv.ros_wire_class(type(msg))().deserialize(buf.getvalue())
    return conv.message_from_ros(received, type(msg))


def test_every_practica_type_with_a_ros1_package_is_supported():
    support = conv.supported_types()
    assert set(support) == set(REGISTRY)
    missing = {n for n, ok in support.items() if not ok}
    assert missing == {"builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration"}


@pytest.mark.parametrize("msg_type", [REGISTRY[n] for n, ok in conv.supported_types().items() if ok],
                         ids=lambda c: c.__name__)
def test_round_trip_preserves_every_field(msg_type):
    msg = filled(msg_type)
    assert msg != msg_type()  # really non-default
    assert wire_round_trip(msg) == msg
    assert wire_round_trip(msg_type()) == msg_type()


def test_header_seq_and_time_fields_map_to_ros1_names():
    msg = msgs.LaserScan()
    msg.header.stamp = msgs.Time(sec=5, nanosec=123_456_789)
    msg.header.frame_id = "laser1"
    ros = conv.message_to_ros(msg)
    assert (ros.header.seq, ros.header.stamp.secs, ros.header.stamp.nsecs) == (0, 5, 123_456_789)
    assert ros._type == "sensor_msgs/LaserScan"
    back = conv.message_from_ros(ros)
    assert back.header.stamp == msg.header.stamp


def test_received_arrays_are_writable_numpy_arrays_of_the_ros_dtype():
    scan = msgs.LaserScan(ranges=np.linspace(0.1, 30, 1440, dtype=np.float32))
    back = wire_round_trip(scan)
    assert back.ranges.dtype == np.float32 and back.ranges.flags.writeable
    back.ranges[back.ranges > 5] = 5.0  # student code may clip in place
    odom = wire_round_trip(filled(msgs.Odometry))
    assert odom.pose.covariance.dtype == np.float64 and odom.pose.covariance.shape == (36,)


def test_plain_lists_are_accepted_where_arrays_are_expected():
    scan = msgs.LaserScan(ranges=[1.0, 2.0, 3.0])
    assert wire_round_trip(scan).ranges.tolist() == [1.0, 2.0, 3.0]


def test_large_map_converts_without_per_cell_python_loops():
    grid = msgs.OccupancyGrid()
    grid.info.width, grid.info.height = 2000, 2500
    grid.data = np.resize(np.array([-1, 0, 100], dtype=np.int8), 2000 * 2500)
    # outbound, rospy's message carries a view of the student's array (serialized as one
    # buffer), inbound a numpy array (what it costs per type: bench/ros1_latency.py)
    ros = conv.message_to_ros(grid)
    assert not isinstance(ros.data, list | tuple)
    assert np.shares_memory(np.asarray(ros.data), grid.data)
    back = wire_round_trip(grid)
    assert isinstance(back.data, np.ndarray) and back.data.dtype == np.int8
    assert np.array_equal(back.data, grid.data)


def test_builtin_interfaces_have_no_ros1_topic_type():
    with pytest.raises(conv.MissingRosType, match="no ROS 1 message"):
        conv.ros_wire_class(msgs.Time)


def test_time_and_qos_helpers_share_the_ros2_vocabulary():
    from practica.node.qos import DurabilityPolicy, HistoryPolicy, QoSProfile

    t = msgs.Time(sec=3, nanosec=7)
    assert conv.time_from_ros(conv.time_to_ros(t)) == t and conv.time_to_ros(t).nsecs == 7
    d = msgs.Duration(sec=1, nanosec=2)
    assert conv.duration_from_ros(conv.duration_to_ros(d)) == d
    assert conv.qos_to_ros(QoSProfile(depth=5)) == {"queue_size": 5, "latch": False}
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    assert conv.qos_to_ros(latched) == {"queue_size": 1, "latch": True}
    assert conv.qos_to_ros(QoSProfile(history=HistoryPolicy.KEEP_ALL))["queue_size"] == 0
