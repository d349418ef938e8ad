"""QoS profiles with rclpy's names, so code that passes ``qos_profile_sensor_data`` or
``QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)`` runs on every backend."""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace


class HistoryPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    KEEP_LAST = 1
    KEEP_ALL = 2


class ReliabilityPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    RELIABLE = 1
    BEST_EFFORT = 2


class DurabilityPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    TRANSIENT_LOCAL = 1
    VOLATILE = 2


@dataclass(frozen=True, slots=True)
class QoSProfile:
    """Depth, history, reliability and durability: the four settings that matter for this course."""

    depth: int = 10
    history: HistoryPolicy = HistoryPolicy.KEEP_LAST
    reliability: ReliabilityPolicy = ReliabilityPolicy.RELIABLE
    durability: DurabilityPolicy = DurabilityPolicy.VOLATILE

    def with_(self, **changes) -> QoSProfile:
        return replace(self, **changes)

    @property
    def transient_local(self) -> bool:
        return self.durability == DurabilityPolicy.TRANSIENT_LOCAL


qos_profile_system_default = QoSProfile()
qos_profile_sensor_data = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
qos_profile_parameters = QoSProfile(depth=1000)
#: What MVSim uses for maps and chassis shapes: a late subscriber still gets the last message.
qos_profile_latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def as_qos(qos: QoSProfile | int | None) -> QoSProfile:
    """Accept what rclpy accepts: a profile or a history depth."""
    if qos is None:
        return qos_profile_system_default
    if isinstance(qos, QoSProfile):
        return qos
    if isinstance(qos, bool) or not isinstance(qos, int):
        raise TypeError(f"qos_profile must be a QoSProfile or an int depth, not {qos!r}")
    if qos < 0:
        raise ValueError(f"QoS depth must be >= 0, got {qos}")
    return QoSProfile(depth=qos)


def compatible(pub: QoSProfile, sub: QoSProfile) -> bool:
    """DDS request/offered rules: a RELIABLE or TRANSIENT_LOCAL subscription needs a publisher
    offering at least that much; otherwise they silently never connect (a classic ROS 2 trap)."""
    if sub.reliability == ReliabilityPolicy.RELIABLE and pub.reliability == ReliabilityPolicy.BEST_EFFORT:
        return False
    if sub.durability == DurabilityPolicy.TRANSIENT_LOCAL and pub.durability == DurabilityPolicy.VOLATILE:
        return False
    return True
