"""rclpy-shaped time: ``node.get_clock().now()`` gives a Time with ``.nanoseconds`` and ``.to_msg()``.

On the simulator backend the clock is simulated time (deterministic, may run faster than the
wall clock); on ROS backends it is the ROS clock.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from practica.msgs.builtin_interfaces import Time as TimeMsg


@dataclass(frozen=True, slots=True, order=True)
class Time:
    nanoseconds: int = 0

    def to_msg(self) -> TimeMsg:
        return TimeMsg.from_nanoseconds(self.nanoseconds)

    def seconds_nanoseconds(self) -> tuple[int, int]:
        return divmod(self.nanoseconds, 1_000_000_000)

    @property
    def sec(self) -> float:
        """Seconds as a float (a convenience rclpy lacks)."""
        return self.nanoseconds * 1e-9

    def __sub__(self, other: Time) -> Duration:
        return Duration(nanoseconds=self.nanoseconds - other.nanoseconds)

    @classmethod
    def from_msg(cls, msg: TimeMsg) -> Time:
        return cls(msg.to_nanoseconds())


@dataclass(frozen=True, slots=True, order=True)
class Duration:
    nanoseconds: int = 0

    @classmethod
    def from_sec(cls, seconds: float) -> Duration:
        return cls(int(round(seconds * 1e9)))

    @property
    def sec(self) -> float:
        return self.nanoseconds * 1e-9


class Clock:
    """Reads the time from whatever the backend says "now" is."""

    def __init__(self, now_ns: Callable[[], int]):
        self._now_ns = now_ns

    def now(self) -> Time:
        return Time(self._now_ns())
