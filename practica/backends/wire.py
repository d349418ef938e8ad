"""The sandbox's wire: what the grader and its sandboxed child say to each other, and how.

One module for both sides (the grader's :mod:`practica.grading.sandbox.process` /
:mod:`~practica.grading.sandbox.remote` / :mod:`~practica.grading.sandbox.bridge` and the child's
:mod:`practica.grading.sandbox._child` / :mod:`practica.backends.channel`), so that the
two can never disagree: the operations and tags, the limits, the framing, and the encoding of
values (pure calls) and messages (the lockstep steps).

**Trust.** The child is the student's code. Everything it sends is plain JSON, decoded here with
limits (:func:`recv_frame`, :func:`decode_value`, :func:`decode_msg` with ``strict=True``) and
never executed. The grader's own frames may carry more: a step's messages go as compact binary
records (:func:`encode_record`), which only the child decodes (:func:`decode_records`); a frame
with binary records from the child is refused (``recv_frame(..., records=False)``, the grader's
way), so the grader parses nothing but JSON from student code.

**Frames.** A 4-byte big-endian length, then the body: UTF-8 JSON, or (grader to child only)
``\\x00``, a 4-byte JSON length, the JSON header and the records. A JSON text never starts with a
NUL byte, so the two cannot be mistaken for each other.

**Records** (one message each): ``<HBI`` (the index of its ``[topic, type]`` in the step's
``topics`` table, the encoding, the payload's length) and the payload. Encoding ``BINARY``: the
message's fields in declaration order, little-endian: floats as f64, ints as i64, bools as one
byte, strings as a u32 length and UTF-8, fixed numeric arrays (covariances) as their raw items,
variable ones (a scan's ranges) as a u32 count and raw items, lists of messages as a u32 count
and each message; an encoder and a decoder are generated once per message class
(:func:`codec`). Anything the generated code does not cover (a field holding an unexpected kind)
falls back to encoding ``JSON``: :func:`encode_msg_packed` as JSON, decoded by
:func:`decode_trusted`, so such a message arrives exactly as it did before binary records existed.
Why binary: a grade forwards tens of thousands of scans, poses and transforms; as JSON the
encoding in the grader and the decoding in the child were the largest CPU cost of the channel
(``bench/grade_profile.py``). The values arrive bit for bit.

**Values** (a pure call's arguments and answer): JSON with tags for what JSON lacks
(:data:`TAG_ARRAY`, :data:`TAG_TUPLE`, :data:`TAG_DICT`, :data:`TAG_MSG`, :data:`TAG_REPR`). An array
keeps its kind both ways: ``b`` bools, ``i`` integers, ``f`` floats (``u`` is sent as ``i``, or as
``f`` when it does not fit 64 signed bits).
"""

from __future__ import annotations

import base64
import dataclasses
import json
import math
import socket
import struct
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from practica.msgs import REGISTRY, Message
from practica.msgs._base import field_names

# ----------------------------------------------------------------------------------- operations
#: grader -> child requests (one JSON object each; the child answers with the request's ``id``)
OP_LOAD, OP_CALL, OP_NODE, OP_EXIT = "load", "call", "node", "exit"
#: grader -> child: the next lockstep step of a node run
OP_STEP = "step"
#: child -> grader: a step answered, the node failed, the node ended on its own
OP_DONE, OP_ERROR, OP_ENDED = "done", "error", "ended"
#: grader -> zygote (its control socket): fork an agent, kill one, its exit status, one more
#: control socket (for a grader's worker process)
ZYGOTE_FORK, ZYGOTE_KILL, ZYGOTE_STATUS, ZYGOTE_CHANNEL = "fork", "kill", "status", "channel"

# ----------------------------------------------------------------------------------- tags
TAG_ARRAY = "__nd__"        #: ``[shape, kind, flat values]``
TAG_TUPLE = "__tuple__"     #: ``[values]``
TAG_DICT = "__dict__"       #: ``[[key, value], ...]`` (keys as strings)
TAG_MSG = "__msg__"         #: ``[ros2 type, fields]``
TAG_REPR = "__repr__"       #: a value that is not data (an object, a function): its type's name
TAG_PACKED = "__packed__"   #: in a JSON-encoded message: a numeric array as ``[dtype, base64]``
PACKED = TAG_PACKED         # its older name

# ----------------------------------------------------------------------------------- limits
#: the largest frame either side accepts (bytes); a bigger length prefix is a protocol error
MAX_FRAME = 8 * 1024 * 1024
#: the longest array / list / string a decoded message may hold
MAX_ITEMS = 100_000
MAX_STR = 4096
#: a value (a pure call's answer): nesting, items of one list or array, characters of one string
MAX_VALUE_DEPTH = 8
MAX_VALUE_ITEMS = 1_000_000
MAX_VALUE_STR = 10_000
#: the largest integer a value may hold (the child sends larger ones as floats)
MAX_INT = 2**63
#: an array's dimensions at most
MAX_DIMS = 4
#: the largest encoded state attribute sent with each step (the grader asks for a few numbers)
MAX_STATE_BYTES = 4096
#: the most attributes one node run may report
MAX_STATE_NAMES = 32
#: topics the grader mirrors to one child at most (a node needs a handful; each is a subscription)
MAX_SUBSCRIPTIONS = 64
#: per step answer: messages, and entries of its ``subs``, ``pubs`` and ``logs`` read
MAX_STEP_MSGS = 1000
MAX_STEP_ENTRIES = 200
#: a zygote control message (one SOCK_SEQPACKET datagram, :func:`send_control`): bytes, and the
#: file descriptors attached to one
MAX_CONTROL = 65536
MAX_CONTROL_FDS = 4

_LEN = struct.Struct(">I")
_RECORD = struct.Struct("<HBI")
BINARY, JSON = 0, 1
_BINARY_MARK = b"\x00"


class ChannelError(RuntimeError):
    """The other side broke the protocol, went away, or did not answer in time."""


# ----------------------------------------------------------------------------------- framing
def _plain(value: Any) -> Any:
    """numpy scalars and arrays (a float32 range copied into a Twist) as plain numbers."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not plain data")


def dumps(obj: Any) -> bytes:
    """``obj`` as the compact JSON of a frame (NaN and infinity allowed, numpy scalars as numbers)."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=True, default=_plain).encode("utf-8")


def send_frame(sock: socket.socket, obj: Any, records: bytes | None = None) -> None:
    """Send ``obj`` as one frame; with ``records`` (the grader's steps only), a binary frame."""
    data = dumps(obj)
    if records is not None:
        data = b"".join((_BINARY_MARK, _LEN.pack(len(data)), data, records))
    if len(data) > MAX_FRAME:
        raise ChannelError(f"frame of {len(data)} bytes exceeds {MAX_FRAME}")
    sock.sendall(_LEN.pack(len(data)) + data)


def _recv_exact(sock: socket.socket, n: int, deadline: float | None) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        if deadline is not None:  # one deadline for the whole frame: a byte at a time cannot stretch it
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            sock.settimeout(left)
        chunk = sock.recv(min(n - len(buf), 1 << 20))
        if not chunk:
            raise ChannelError("the other side closed the channel")
        buf += chunk
    return bytes(buf)


def recv_frame(sock: socket.socket, timeout: float | None = None, *, records: bool = False) -> Any:
    """The next frame, waiting at most ``timeout`` wall seconds (None: forever).

    ``records=False`` (the grader reading the child): a JSON frame only, else :class:`ChannelError`.
    ``records=True`` (the child reading the grader): ``(obj, records)``, ``records`` ``b""`` for a
    JSON frame."""
    sock.settimeout(timeout)
    deadline = None if timeout is None else time.monotonic() + timeout
    try:
        (n,) = _LEN.unpack(_recv_exact(sock, 4, deadline))
        if n > MAX_FRAME:
            raise ChannelError(f"a frame of {n} bytes announced (limit {MAX_FRAME})")
        data = _recv_exact(sock, n, deadline)
    except TimeoutError:
        raise ChannelError(f"no answer within {timeout:g} s") from None
    except OSError as exc:
        raise ChannelError(f"channel broken: {exc}") from None
    blob = b""
    if data[:1] == _BINARY_MARK:
        if not records:
            raise ChannelError("a frame with binary records (only the grader sends those)")
        if len(data) < 5 or _LEN.unpack_from(data, 1)[0] > len(data) - 5:
            raise ChannelError("a malformed binary frame")
        m = _LEN.unpack_from(data, 1)[0]
        data, blob = data[5:5 + m], data[5 + m:]
    try:
        obj = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:  # nested too deep: RecursionError
        raise ChannelError(f"a frame that is not JSON: {str(exc)[:200]}") from None
    return (obj, blob) if records else obj


# ----------------------------------------------------------------------------------- zygote control
def send_control(sock: socket.socket, obj: Any, fds: list[int] | None = None) -> None:
    """One control message (grader <-> zygote, :data:`ZYGOTE_FORK` ...): a SOCK_SEQPACKET datagram
    of JSON, with ``fds`` attached (a new agent's socket, another control socket)."""
    data = dumps(obj)
    if len(data) > MAX_CONTROL:
        raise ChannelError(f"a control message of {len(data)} bytes exceeds {MAX_CONTROL}")
    try:
        if fds:
            socket.send_fds(sock, [data], fds)
        else:
            sock.send(data)
    except OSError as exc:
        raise ChannelError(f"control channel broken: {exc}") from None


def recv_control(sock: socket.socket, timeout: float | None = None, *, fds: bool = False) -> tuple[Any, list[int]]:
    """The next control message and the file descriptors attached (``fds=True``: up to
    :data:`MAX_CONTROL_FDS`, else none are taken), waiting at most ``timeout`` wall seconds.
    The message is None when it is not JSON; :class:`ChannelError` when the other side is gone
    or did not answer in time."""
    try:
        if timeout is not None or sock.gettimeout() is not None:
            sock.settimeout(timeout)
        if fds:
            data, got, _flags, _addr = socket.recv_fds(sock, MAX_CONTROL, MAX_CONTROL_FDS)
        else:
            data, got = sock.recv(MAX_CONTROL), []
    except OSError as exc:
        raise ChannelError(f"control channel broken: {exc}") from None
    if not data:
        raise ChannelError("the other side closed the control channel")
    try:
        return json.loads(data), list(got)
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None, list(got)


# ----------------------------------------------------------------------------------- values
def _array_body(value: np.ndarray) -> list[Any]:
    """``[shape, kind, flat]`` of a numeric array, its values of its kind (see the module docstring)."""
    kind = value.dtype.kind
    if kind == "b":
        return [list(value.shape), "b", value.ravel().tolist()]
    if kind in "iu" and (kind == "i" or value.size == 0 or int(value.max()) < MAX_INT):
        return [list(value.shape), "i", value.astype(np.int64).ravel().tolist()]
    return [list(value.shape), "f", value.astype(np.float64).ravel().tolist()]


def encode_value(value: Any, depth: int = 0) -> Any:
    """A return value as plain JSON data (the child's answers): arrays, tuples, mappings, messages
    and numpy scalars tagged; anything else as :data:`TAG_REPR` with its type's name."""
    if depth > MAX_VALUE_DEPTH:
        return {TAG_REPR: "nested too deep"}
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, int):
        return value if abs(value) < MAX_INT else float(value)
    if isinstance(value, float):
        return value
    if isinstance(value, np.generic):
        item = value.item()
        return item if isinstance(item, (bool, int, float)) else {TAG_REPR: type(value).__name__}
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf" or value.size > MAX_VALUE_ITEMS:  # (more than MAX_DIMS: refused there)
            return {TAG_REPR: f"ndarray dtype={value.dtype} size={value.size}"}
        return {TAG_ARRAY: _array_body(value)}
    if isinstance(value, tuple):
        return {TAG_TUPLE: [encode_value(v, depth + 1) for v in value[:MAX_VALUE_ITEMS]]}
    if isinstance(value, list):
        return [encode_value(v, depth + 1) for v in value[:MAX_VALUE_ITEMS]]
    if isinstance(value, dict):
        return {TAG_DICT: [[str(k)[:200], encode_value(v, depth + 1)] for k, v in list(value.items())[:1000]]}
    if isinstance(value, Message):
        return {TAG_MSG: [value.ros2_type(), value.to_dict()]}
    return {TAG_REPR: type(value).__name__[:100]}


def encode_arg(value: Any) -> Any:
    """The grader's inputs as plain data for the child: what :func:`encode_value` makes of them
    (the grader's arguments are data: never a :data:`TAG_REPR`)."""
    if isinstance(value, np.ndarray) and value.dtype.kind not in "biuf":
        value = value.astype(np.float64)
    return encode_value(value)


def printable(text: str) -> str:
    """``text`` with control characters shown as escapes: a student's string (an exception message,
    a type name, a log line) must not carry terminal escape sequences into the instructor's
    terminal (clearing it, repainting a fake TOTAL) or newlines into one-line feedback."""
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in text)


class Opaque:
    """Stands for a value the child could not send as data (an object, a function...)."""

    def __init__(self, what: str):
        self.what = printable(what)

    def __repr__(self) -> str:
        return f"<{self.what}>"


def _is_int(x: Any) -> bool:
    return type(x) is int or (isinstance(x, int) and not isinstance(x, bool))


def _decode_array(body: Any) -> np.ndarray:
    if not (isinstance(body, list) and len(body) == 3 and isinstance(body[0], list)
            and all(_is_int(n) and 0 <= n <= MAX_VALUE_ITEMS for n in body[0]) and len(body[0]) <= MAX_DIMS
            and body[1] in ("b", "i", "f") and isinstance(body[2], list) and len(body[2]) <= MAX_VALUE_ITEMS):
        raise ChannelError("a malformed array")
    shape, kind, flat = body
    if math.prod(shape) != len(flat):
        raise ChannelError("an array whose shape and data disagree")
    if kind == "b":
        if not all(type(x) is bool for x in flat):
            raise ChannelError("an array whose shape and data disagree")
        return np.asarray(flat, dtype=bool).reshape(shape)
    if kind == "i":
        if not all(_is_int(x) and abs(x) < MAX_INT for x in flat):
            raise ChannelError("an array whose shape and data disagree")
        return np.asarray(flat, dtype=np.int64).reshape(shape)
    if not all(type(x) is float or (_is_int(x) and abs(x) <= MAX_INT) for x in flat):
        raise ChannelError("an array whose shape and data disagree")
    return np.asarray(flat, dtype=np.float64).reshape(shape)


def decode_value(value: Any, depth: int = 0) -> Any:
    """A value rebuilt as data (numbers, strings, lists, tuples, dicts, numpy arrays, messages,
    :class:`Opaque`), or :class:`ChannelError` when it is not plain data within the limits.
    The grader decodes every answer of the child this way; the child its arguments too."""
    if depth > MAX_VALUE_DEPTH:
        raise ChannelError("a value nested too deep")
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_INT:
        raise ChannelError("an integer too large")  # the child sends big ints as floats; float() would raise here
    if value is None or isinstance(value, (bool, int, float)):
        return value
    if isinstance(value, str):
        if len(value) > MAX_VALUE_STR:
            raise ChannelError("a string too long")
        return value
    if isinstance(value, list):
        if len(value) > MAX_VALUE_ITEMS:
            raise ChannelError("a list too long")
        return [decode_value(v, depth + 1) for v in value]
    if isinstance(value, dict) and len(value) == 1:
        (tag, body), = value.items()
        if tag == TAG_ARRAY:
            return _decode_array(body)
        if tag == TAG_TUPLE and isinstance(body, list):
            return tuple(decode_value(v, depth + 1) for v in body[:MAX_VALUE_ITEMS])
        if tag == TAG_DICT and isinstance(body, list):
            out = {}
            for kv in body[:1000]:
                if not (isinstance(kv, list) and len(kv) == 2 and isinstance(kv[0], str)):
                    raise ChannelError("a malformed mapping")
                out[kv[0][:200]] = decode_value(kv[1], depth + 1)
            return out
        if tag == TAG_MSG and isinstance(body, list) and len(body) == 2:
            return decode_msg(body[0], body[1], strict=False)
        if tag == TAG_REPR and isinstance(body, str):
            return Opaque(body[:100])
    raise ChannelError("an answer that is not plain data")


# ----------------------------------------------------------------------------------- messages as JSON
# element types of the list fields whose annotation is a bare ``list``
_LIST_ITEMS = {("tf2_msgs/msg/TFMessage", "transforms"): "geometry_msgs/msg/TransformStamped",
               ("visualization_msgs/msg/Marker", "points"): "geometry_msgs/msg/Point",
               ("visualization_msgs/msg/Marker", "colors"): "std_msgs/msg/ColorRGBA"}


def encode_msg(msg: Message) -> dict[str, Any]:
    """Plain fields of ``msg`` (arrays as lists; NaN/inf kept, JSON here allows them): what the
    child sends the grader (decoded there with ``strict=True``)."""
    return msg.to_dict()


def encode_msg_packed(msg: Message) -> dict[str, Any]:
    """:func:`encode_msg` with numeric arrays (a scan's ranges, covariances) as their raw bytes in
    base64, tagged ``{"__packed__": [dtype, base64]}``: a grader's message that its binary record
    cannot hold (the fallback of :func:`encode_record`). Only the grader's side packs:
    :func:`decode_msg` accepts packed arrays only when not ``strict``, so a child can never send
    the grader bytes to unpack."""
    out: dict[str, Any] = {}
    for name in field_names(type(msg)):
        out[name] = _packed(getattr(msg, name))
    return out


def _packed(value: Any) -> Any:
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, Message):
        return encode_msg_packed(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fiu" and value.ndim == 1:
            return {TAG_PACKED: [value.dtype.str, base64.b64encode(value.tobytes()).decode("ascii")]}
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_packed(v) for v in value]
    return value


def _unpacked(value: Any, dtype: np.dtype, at: str) -> np.ndarray:
    """A packed array (:func:`encode_msg_packed`) as an array of ``dtype``."""
    body = value.get(TAG_PACKED)
    if not isinstance(body, list) or len(body) != 2 or not all(isinstance(b, str) for b in body):
        raise ChannelError(f"{at}: a malformed packed array")
    try:
        kind = np.dtype(body[0])
        if kind.kind not in "fiu":
            raise TypeError(kind)
        raw = base64.b64decode(body[1], validate=True)
        if len(raw) > MAX_ITEMS * kind.itemsize:
            raise ChannelError(f"{at}: expected a list of at most {MAX_ITEMS} numbers")
        return np.frombuffer(raw, dtype=kind).astype(dtype)
    except (TypeError, ValueError) as exc:
        raise ChannelError(f"{at}: a malformed packed array ({exc})") from None


def _float(value: Any, where: str, strict: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ChannelError(f"{where}: expected a number, got {type(value).__name__}")
    try:
        f = float(value)
    except OverflowError:  # an int beyond float's range
        raise ChannelError(f"{where}: a number too large") from None
    if strict and not math.isfinite(f):
        raise ChannelError(f"{where}: {f} is not a finite number")
    return f


def _item_type(cls: type, name: str, annotation: Any) -> str | None:
    key = (cls._type, name)
    if key in _LIST_ITEMS:
        return _LIST_ITEMS[key]
    text = str(annotation)
    if text.startswith("list[") and text.endswith("]"):
        inner = text[5:-1]
        for type_name, c in REGISTRY.items():
            if c.__name__ == inner:
                return type_name
    return None


_FIELDS: dict[type, dict[str, dataclasses.Field]] = {}


def _fields_of(cls: type) -> dict[str, dataclasses.Field]:
    """Field name -> field of message class ``cls``, computed once per class (every message a
    node publishes is decoded here)."""
    fields = _FIELDS.get(cls)
    if fields is None:
        fields = _FIELDS[cls] = {f.name: f for f in dataclasses.fields(cls)}
    return fields


def _float_array(value: list[Any], dtype: np.dtype, at: str) -> np.ndarray:
    """A list of plain numbers (NaN and inf allowed, as in a scan's ranges) as an array. The
    common case, only ints and floats, is converted at once; anything else (a bool, a string, an
    int beyond float's range) goes number by number for :func:`_float`'s precise error."""
    if all(type(v) is float or type(v) is int for v in value):
        try:
            return np.array(value, dtype=np.float64).astype(dtype, copy=False)
        except OverflowError:
            pass
    return np.array([_float(v, at, False) for v in value], dtype=dtype)


def decode_msg(type_name: str, data: Any, *, strict: bool = True, where: str = "") -> Message:
    """A message of ``type_name`` rebuilt from plain ``data``; :class:`ChannelError` if malformed.

    ``strict`` (what the grader uses on anything a child sent): numbers must be finite, unknown
    fields, wrong kinds and oversized arrays are refused.
    """
    cls = REGISTRY.get(type_name) if isinstance(type_name, str) else None
    if cls is None:
        raise ChannelError(f"{where or 'message'}: unknown message type {type_name!r}")
    if not isinstance(data, dict):
        raise ChannelError(f"{where or type_name}: expected a mapping of fields")
    msg = cls()
    fields = _fields_of(cls)
    for key, value in data.items():
        at = f"{where or type_name}.{key}"
        f = fields.get(key)
        if f is None:
            if strict:
                raise ChannelError(f"{at}: no such field")
            continue
        default = getattr(msg, key)
        if isinstance(default, Message):
            setattr(msg, key, decode_msg(default._type, value, strict=strict, where=at))
        elif isinstance(default, np.ndarray):
            if not strict and isinstance(value, dict) and TAG_PACKED in value:
                arr = _unpacked(value, default.dtype, at)
                if default.size and arr.shape != default.shape:
                    raise ChannelError(f"{at}: expected {default.size} numbers, got {arr.size}")
                setattr(msg, key, arr)
                continue
            if not isinstance(value, list) or len(value) > MAX_ITEMS:
                raise ChannelError(f"{at}: expected a list of at most {MAX_ITEMS} numbers")
            if default.dtype.kind == "f":
                arr = _float_array(value, default.dtype, at)
            else:
                if not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
                    raise ChannelError(f"{at}: expected integers")
                arr = np.array(value, dtype=default.dtype)
            if default.size and arr.shape != default.shape:
                raise ChannelError(f"{at}: expected {default.size} numbers, got {arr.size}")
            setattr(msg, key, arr)
        elif isinstance(default, list):
            item = _item_type(cls, key, f.type)
            if item is None or not isinstance(value, list) or len(value) > MAX_ITEMS:
                raise ChannelError(f"{at}: expected a list of messages")
            setattr(msg, key, [decode_msg(item, v, strict=strict, where=f"{at}[{i}]") for i, v in enumerate(value)])
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise ChannelError(f"{at}: expected true/false")
            setattr(msg, key, value)
        elif isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int) or abs(value) > 2**63:
                raise ChannelError(f"{at}: expected an integer")
            setattr(msg, key, value)
        elif isinstance(default, float):
            setattr(msg, key, _float(value, at, strict))
        elif isinstance(default, str):
            if not isinstance(value, str) or len(value) > MAX_STR:
                raise ChannelError(f"{at}: expected a string of at most {MAX_STR} characters")
            setattr(msg, key, value)
        else:  # pragma: no cover - a message field kind this codec does not know
            raise ChannelError(f"{at}: unsupported field kind {type(default).__name__}")
    return msg


class _NotPlain(Exception):
    """Raised by :func:`decode_trusted` on anything but the common case (it then defers)."""


#: message class -> {field name: (kind, detail)}, from a default instance (see :func:`_plan`)
_PLANS: dict[type, dict[str, tuple[str, Any]]] = {}


def _plan(cls: type) -> dict[str, tuple[str, Any]]:
    """What each field of ``cls`` holds, read once from a default instance: the branches
    :func:`decode_msg` would take for it."""
    plan = _PLANS.get(cls)
    if plan is None:
        default, fields, plan = cls(), _fields_of(cls), {}
        for name in field_names(cls):
            value = getattr(default, name)
            if isinstance(value, Message):
                plan[name] = ("msg", value._type)
            elif isinstance(value, np.ndarray):
                plan[name] = ("array", (value.dtype, value.shape if value.size else None))
            elif isinstance(value, list):
                plan[name] = ("list", _item_type(cls, name, fields[name].type))
            elif isinstance(value, bool):
                plan[name] = ("bool", None)
            elif isinstance(value, int):
                plan[name] = ("int", None)
            elif isinstance(value, float):
                plan[name] = ("float", None)
            elif isinstance(value, str):
                plan[name] = ("str", None)
            else:
                plan[name] = ("other", None)
        _PLANS[cls] = plan
    return plan


def _decode_plain(type_name: str, data: Any) -> Message:
    cls = REGISTRY.get(type_name) if isinstance(type_name, str) else None
    if cls is None or not isinstance(data, dict):
        raise _NotPlain
    plan = _plan(cls)
    msg = cls()
    for key, value in data.items():
        kind = plan.get(key)
        if kind is None:
            continue  # not strict: an unknown field is skipped
        tag, detail = kind
        t = type(value)
        if tag == "float" and (t is float or t is int):
            setattr(msg, key, float(value))
        elif tag == "int" and t is int and abs(value) <= 2**63:
            setattr(msg, key, value)
        elif tag == "str" and t is str and len(value) <= MAX_STR:
            setattr(msg, key, value)
        elif tag == "bool" and t is bool:
            setattr(msg, key, value)
        elif tag == "msg" and t is dict:
            setattr(msg, key, _decode_plain(detail, value))
        elif tag == "array" and t is dict and TAG_PACKED in value:
            dtype, shape = detail
            arr = _unpacked(value, dtype, key)
            if shape is not None and arr.shape != shape:
                raise _NotPlain
            setattr(msg, key, arr)
        elif tag == "list" and detail is not None and t is list and len(value) <= MAX_ITEMS:
            setattr(msg, key, [_decode_plain(detail, v) for v in value])
        else:
            raise _NotPlain
    return msg


def decode_trusted(type_name: str, data: Any) -> Message:
    """``decode_msg(type_name, data, strict=False)``, for a JSON record the grader sent a child:
    the same message, built from a per-class plan of its fields. Anything but the common case (a
    number where a string belongs, an int beyond float's range, an array as a list) is left to
    :func:`decode_msg`, so results and errors are exactly its own."""
    try:
        return _decode_plain(type_name, data)
    except (_NotPlain, ChannelError, OverflowError, RecursionError):
        return decode_msg(type_name, data, strict=False)


# ----------------------------------------------------------------------------------- messages as binary records
class _Fallback(Exception):
    """The generated encoder met a field it does not hold as expected: encode the message as JSON."""


class Codec:
    """The generated binary encoder and decoder of one message class (see :func:`codec`).

    ``encode(msg) -> bytes`` raises (struct.error, TypeError, AttributeError, OverflowError,
    ValueError, _Fallback) on anything it does not cover; ``decode(buf, offset) -> (msg, offset)``."""

    __slots__ = ("cls", "decode", "encode", "source")

    def __init__(self, cls: type, encode: Callable[[Any], bytes], decode: Callable[[bytes, int], tuple[Any, int]],
                 source: str):
        self.cls, self.encode, self.decode, self.source = cls, encode, decode, source


_CODECS: dict[type, Codec | None] = {}
_ENCODE_ERRORS = (struct.error, TypeError, AttributeError, OverflowError, ValueError, _Fallback)


def _array_for_wire(value: Any, dtype: np.dtype, size: int | None) -> np.ndarray:
    """A message's numeric array as the contiguous 1-D array of its field's dtype that is sent
    (``size``: the fixed length of a covariance, None for a variable one); :class:`_Fallback` for
    anything else (a list, a 2-D array, another kind), which the JSON encoding then carries as before."""
    if type(value) is not np.ndarray or value.ndim != 1 or value.dtype.kind not in "fiu":
        raise _Fallback
    if (size is not None and value.size != size) or value.size > MAX_ITEMS:
        raise _Fallback
    return np.ascontiguousarray(value, dtype=dtype)


class _Gen:
    """Writes the source of one class's encoder and decoder (fields depth-first, in declaration order)."""

    def __init__(self) -> None:
        self.env: dict[str, Any] = {"_Fallback": _Fallback, "_arr": _array_for_wire, "_np": np, "_str": str,
                                    "_frombuffer": np.frombuffer, "_bytes": bytes}
        self.n = 0
        self.enc: list[str] = []        # prelude lines of the encoder
        self.items: list[tuple[str, str]] = []  # ("f", "<fmt>:<expr>") or ("b", expr), in wire order
        self.dec: list[str] = []        # lines of the decoder

    def var(self, prefix: str) -> str:
        self.n += 1
        return f"{prefix}{self.n}"

    def const(self, value: Any, prefix: str = "K") -> str:
        name = self.var(prefix)
        self.env[name] = value
        return name

    # the decoder reads what the encoder wrote, item by item: fixed items are batched into one struct
    def _flush_decoder(self, pending: list[tuple[str, str]]) -> None:
        if not pending:
            return
        fmt = "<" + "".join(f for f, _ in pending)
        s = self.const(struct.Struct(fmt), "S")
        names = ", ".join(v for _, v in pending)
        self.dec.append(f"    {names}{',' if len(pending) == 1 else ''} = {s}.unpack_from(buf, off)")
        self.dec.append(f"    off += {struct.calcsize(fmt)}")
        pending.clear()

    def message(self, cls: type, expr: str, pending: list[tuple[str, str]]) -> str:
        """Emit the fields of ``expr`` (an instance of ``cls``); returns the decoder's expression
        that builds it."""
        default = cls()
        fields = _fields_of(cls)
        if any(not f.init or f.kw_only for f in fields.values()):
            raise _Fallback  # built positionally below
        parts = []
        for name in field_names(cls):
            value = getattr(default, name)
            src = f"{expr}.{name}"
            if isinstance(value, Message):
                sub = self.var("m")
                sub_cls = self.const(type(value), "C")
                self.enc.append(f"    {sub} = {src}")
                self.enc.append(f"    if type({sub}) is not {sub_cls}: raise _Fallback")
                parts.append(self.message(type(value), sub, pending))
            elif isinstance(value, bool):
                v = self.var("v")
                self.enc.append(f"    {v} = {src}")
                self.enc.append(f"    if type({v}) is not bool: raise _Fallback")
                self.items.append(("f", f"?:{v}"))
                pending.append(("?", v))
                parts.append(v)
            elif isinstance(value, int):
                v = self.var("v")
                self.items.append(("f", f"q:{src}"))
                pending.append(("q", v))
                parts.append(v)
            elif isinstance(value, float):
                v = self.var("v")
                self.items.append(("f", f"d:{src}"))
                pending.append(("d", v))
                parts.append(v)
            elif isinstance(value, str):
                t, s, n, v = self.var("t"), self.var("s"), self.var("n"), self.var("v")
                self.enc.append(f"    {t} = {src}")
                self.enc.append(f"    if type({t}) is not str or len({t}) > {MAX_STR}: raise _Fallback")
                self.enc.append(f"    {s} = {t}.encode('utf-8', 'surrogatepass')")
                self.items += [("f", f"I:len({s})"), ("b", s)]
                pending.append(("I", n))
                self._flush_decoder(pending)
                self.dec.append(f"    {v} = _str(buf[off:off + {n}], 'utf-8', 'surrogatepass')")
                self.dec.append(f"    off += {n}")
                parts.append(v)
            elif isinstance(value, np.ndarray):
                a, v = self.var("a"), self.var("v")
                dt = self.const(value.dtype, "D")
                size = value.size if value.size else None
                self.enc.append(f"    {a} = _arr({src}, {dt}, {size})")
                if size is None:
                    n = self.var("n")
                    self.items.append(("f", f"I:{a}.size"))
                    pending.append(("I", n))
                    count = n
                else:
                    count = str(size)
                self.items.append(("b", a))
                self._flush_decoder(pending)
                self.dec.append(f"    {v} = _frombuffer(buf, {dt}, {count}, off).copy()")
                self.dec.append(f"    off += {count} * {value.dtype.itemsize}")
                parts.append(v)
            elif isinstance(value, list):
                item = _item_type(cls, name, fields[name].type)
                item_codec = codec(REGISTRY[item]) if item is not None else None
                if item_codec is None:
                    raise _Fallback
                lst, e, n, v = self.var("l"), self.var("e"), self.var("n"), self.var("v")
                enc_item, dec_item = self.const(item_codec.encode, "E"), self.const(item_codec.decode, "F")
                item_cls = self.const(item_codec.cls, "C")
                self.enc.append(f"    {lst} = {src}")
                self.enc.append(f"    if type({lst}) is not list and type({lst}) is not tuple: raise _Fallback")
                self.enc.append(f"    if len({lst}) > {MAX_ITEMS}: raise _Fallback")
                self.enc.append(f"    for x in {lst}:")
                self.enc.append(f"        if type(x) is not {item_cls}: raise _Fallback")
                self.enc.append(f"    {e} = b''.join([{enc_item}(x) for x in {lst}])")
                self.items += [("f", f"I:len({lst})"), ("b", e)]
                pending.append(("I", n))
                self._flush_decoder(pending)
                self.dec.append(f"    {v} = []")
                self.dec.append(f"    for _ in range({n}):")
                self.dec.append(f"        x, off = {dec_item}(buf, off)")
                self.dec.append(f"        {v}.append(x)")
                parts.append(v)
            else:
                raise _Fallback
        build = self.const(cls, "C")
        return f"{build}({', '.join(parts)})"

    def encoder_body(self) -> list[str]:
        out, fixed = [], []
        pieces = []
        for kind, body in self.items + [("end", "")]:
            if kind == "f":
                fixed.append(body)
                continue
            if fixed:
                fmt = "<" + "".join(b.split(":", 1)[0] for b in fixed)
                s = self.const(struct.Struct(fmt).pack, "P")
                pieces.append(f"{s}({', '.join(b.split(':', 1)[1] for b in fixed)})")
                fixed = []
            if kind == "b":
                pieces.append(body)
        out.append(f"    return b''.join(({', '.join(pieces)},))" if pieces else "    return b''")
        return out


def codec(cls: type) -> Codec | None:
    """The binary codec of message class ``cls`` (generated once), or None when its fields are of
    a kind it does not cover (its messages then always go as JSON records)."""
    if cls in _CODECS:
        return _CODECS[cls]
    _CODECS[cls] = None  # while generating (a message type never contains itself)
    gen = _Gen()
    try:
        pending: list[tuple[str, str]] = []
        build = gen.message(cls, "msg", pending)
        gen._flush_decoder(pending)
    except _Fallback:
        return None
    enc_src = "def encode(msg):\n" + "\n".join(gen.enc + gen.encoder_body()) + "\n"
    dec_src = "def decode(buf, off):\n" + "\n".join(gen.dec + [f"    return {build}, off"]) + "\n"
    env = dict(gen.env)
    exec(compile(enc_src + dec_src, f"<wire codec {cls._type}>", "exec"), env)  # noqa: S102 - our own source
    _CODECS[cls] = out = Codec(cls, env["encode"], env["decode"], enc_src + dec_src)
    return out


def encode_record(index: int, msg: Message) -> bytes:
    """One message of a step (the grader's side): its binary record, or its JSON record when the
    binary encoding does not cover it (:func:`codec`)."""
    c = codec(type(msg))
    if c is not None:
        try:
            payload = c.encode(msg)
            return _RECORD.pack(index, BINARY, len(payload)) + payload
        except _ENCODE_ERRORS:
            pass
    payload = dumps(encode_msg_packed(msg))
    return _RECORD.pack(index, JSON, len(payload)) + payload


def decode_records(blob: bytes, topics: list[Any]) -> Iterator[tuple[str, str, Message]]:
    """The messages of a step's records (the child's side, from the grader: trusted input, checked
    for consistency only), as ``(topic, type, message)`` in the order they were sent."""
    off, end = 0, len(blob)
    while off < end:
        if end - off < _RECORD.size:
            raise ChannelError("a truncated record")
        index, how, n = _RECORD.unpack_from(blob, off)
        off += _RECORD.size
        if index >= len(topics) or off + n > end:
            raise ChannelError("a malformed record")
        topic, type_name = topics[index]
        if how == BINARY:
            c = codec(REGISTRY[type_name])
            if c is None:
                raise ChannelError(f"a binary record of {type_name}, which has no binary encoding")
            try:
                msg, stop = c.decode(blob, off)
            except (struct.error, ValueError, UnicodeDecodeError) as exc:
                raise ChannelError(f"a malformed record of {type_name} ({exc})") from None
            if stop != off + n:
                raise ChannelError(f"a record of {type_name} whose length disagrees with its fields")
        else:
            msg = decode_trusted(type_name, json.loads(blob[off:off + n]))
        off += n
        yield topic, type_name, msg


__all__ = ["BINARY", "JSON", "MAX_FRAME", "MAX_INT", "MAX_ITEMS", "MAX_STATE_BYTES", "MAX_STATE_NAMES", "MAX_STR",
           "MAX_SUBSCRIPTIONS", "MAX_VALUE_DEPTH", "MAX_VALUE_ITEMS", "MAX_VALUE_STR", "OP_CALL", "OP_DONE",
           "OP_ENDED", "OP_ERROR", "OP_EXIT", "OP_LOAD", "OP_NODE", "OP_STEP", "PACKED", "TAG_ARRAY", "TAG_DICT",
           "TAG_MSG", "TAG_PACKED", "TAG_REPR", "TAG_TUPLE", "ZYGOTE_CHANNEL", "ZYGOTE_FORK", "ZYGOTE_KILL", "ZYGOTE_STATUS",
           "ChannelError", "Codec", "MAX_CONTROL", "MAX_CONTROL_FDS", "Opaque", "codec", "decode_msg", "decode_records", "decode_trusted",
           "decode_value", "dumps", "encode_arg", "encode_msg", "encode_msg_packed", "encode_record",
           "encode_value", "printable", "recv_control", "recv_frame", "send_control", "send_frame"]
