"""builtin_interfaces: Time and Duration (seconds + nanoseconds, as ROS 2 has them)."""

from __future__ import annotations

from ._base import Message, message


@message("builtin_interfaces/msg/Time")
class Time(Message):
    sec: int = 0
    nanosec: int = 0

    @classmethod
    def from_sec(cls, seconds: float) -> Time:
        ns = int(round(seconds * 1e9))
        return cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    @classmethod
    def from_nanoseconds(cls, ns: int) -> Time:
        return cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def to_sec(self) -> float:
        return self.sec + self.nanosec * 1e-9

    def to_nanoseconds(self) -> int:
        return self.sec * 1_000_000_000 + self.nanosec


@message("builtin_interfaces/msg/Duration")
class Duration(Message):
    sec: int = 0
    nanosec: int = 0

    def to_sec(self) -> float:
        return self.sec + self.nanosec * 1e-9
