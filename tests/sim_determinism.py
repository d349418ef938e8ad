"""A fingerprint of what the simulator produces for a world, a seed and fixed commands: every
physics step's state and every measurement (``Simulator``), and every message ``SimNode``
publishes on the sim bus, each reduced to digests.

Why: the grader, the checks and the students' results depend on the simulator being the same
function of (world, seed, commands) after a refactor, bit for bit, noise included. A digest per
stream and per simulated second is small enough to commit (``tests/data/sim_determinism.json``)
and says where two runs part.

Regenerate the fixture (only when a change of numbers is intended, and say so in the commit)::

    .venv/bin/python -m tests.sim_determinism --write
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

#: (world, seed): two laser worlds of the labs, a laser + IMU world, the IMU-before-laser world
#: of the tests (its laser noise must not depend on the IMU's stream)
CASES = (("mvsim_slam", 3), ("demo_2robots", 3), ("demo_turtlebot_world", 3),
         ("tests/data/worlds/imu_robot.world.xml", 3))
SECONDS = 3.0
CHECKPOINTS = (1.0, 2.0, 3.0)
FIXTURE = Path(__file__).parent / "data" / "sim_determinism.json"
REPO = Path(__file__).resolve().parents[1]


def command(i: int, t: float) -> tuple[float, float]:
    """The twist vehicle ``i`` is given at simulated time ``t``: straight, turning, reversing
    (piecewise constant: no maths library in the commands)."""
    sign = -1.0 if i % 2 else 1.0
    if t < 1.0:
        return 0.6, 0.0
    if t < 2.0:
        return 0.4, 0.6 * sign
    return -0.3, -0.4 * sign


def _world(name: str) -> Any:
    return str(REPO / name) if name.startswith("tests/") else name


class _Streams:
    """sha256 per named stream, snapshotted at each checkpoint."""

    def __init__(self) -> None:
        self._h: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.snapshots: dict[str, list[str]] = {}

    def add(self, stream: str, data: bytes) -> None:
        h = self._h.get(stream)
        if h is None:
            h = self._h[stream] = hashlib.sha256()
            self.counts[stream] = 0
        h.update(data)
        self.counts[stream] += 1

    def snapshot(self) -> None:
        for stream, h in self._h.items():
            self.snapshots.setdefault(stream, []).append(h.hexdigest()[:16])

    def result(self) -> dict[str, Any]:
        return {s: {"count": self.counts[s], "digests": self.snapshots.get(s, [])}
                for s in sorted(self._h)}


def _event_bytes(ev: Any) -> bytes:
    """A measurement's fields, exactly: arrays as their bytes, numbers by repr (round-trips)."""
    parts = [type(ev).__name__]
    for name, value in ev._asdict().items():
        if isinstance(value, np.ndarray):
            parts.append(f"{name}={value.dtype.str}:{value.tobytes().hex()}")
        else:
            parts.append(f"{name}={value!r}")
    return "|".join(parts).encode()


def record_simulator(world: str, seed: int) -> dict[str, Any]:
    """Every step's fleet state and odometry rows, and every measurement, as digests."""
    from practica.sim import load_world
    from practica.sim.simulator import Simulator
    from practica.worlds import resolve_world

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = load_world(resolve_world(_world(world)), seed=seed)
    sim = Simulator(spec, seed=seed)
    vehicles = list(sim.vehicles.values())
    streams = _Streams()
    steps = int(round(SECONDS / sim.dt))
    marks = {int(round(c / sim.dt)) for c in CHECKPOINTS}
    for n in range(1, steps + 1):
        t = (n - 1) * sim.dt
        for i, v in enumerate(vehicles):
            v.set_twist(*command(i, t))
        for ev in sim.step():
            streams.add(f"{ev.vehicle}/{ev.sensor}", _event_bytes(ev))
        streams.add("state", sim.fleet.state.tobytes())
        streams.add("odometry", sim.fleet.odometry.tobytes())
        if n in marks:
            streams.snapshot()
    return streams.result()


def record_node(world: str, seed: int) -> dict[str, Any]:
    """Every message SimNode publishes (all its topics subscribed), by topic, as digests."""
    import practica
    from practica.backends.wire import encode_msg_packed
    from practica.msgs import REGISTRY, Twist
    from practica.node.qos import QoSProfile

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctx = practica.connect("sim", world=_world(world), seed=seed)
    try:
        sim = ctx.sim
        client = ctx.create_node("determinism_probe")
        streams = _Streams()
        topics = [(t, types[0]) for t, types in ctx.backend.get_topic_names_and_types()
                  if not t.endswith("cmd_vel")]
        for topic, type_name in topics:
            def on_msg(msg: Any, topic: str = topic) -> None:
                body = json.dumps(encode_msg_packed(msg), sort_keys=True, allow_nan=True)
                streams.add(topic, body.encode())
            (pub,) = ctx.backend.get_endpoints_info_by_topic(topic, "PUBLISHER")
            qos = QoSProfile(depth=100, durability=pub.qos_profile.durability,  # latched ones replay
                             reliability=pub.qos_profile.reliability)
            client.create_subscription(REGISTRY[type_name], topic, on_msg, qos)
        pubs = [client.create_publisher(Twist, sim.topic(name, "cmd_vel"), 10)
                for name in sim.simulator.vehicles]

        def drive() -> None:
            t = sim.simulator.time
            for i, pub in enumerate(pubs):
                msg = Twist()
                msg.linear.x, msg.angular.z = command(i, t)
                pub.publish(msg)

        client.create_timer(0.05, drive)
        drive()
        elapsed = 0.0
        for c in CHECKPOINTS:
            ctx.spin_for(c - elapsed)
            elapsed = c
            streams.snapshot()
        return streams.result()
    finally:
        ctx.shutdown()


def record_all() -> dict[str, Any]:
    return {f"{world}@{seed}": {"simulator": record_simulator(world, seed),
                                "node": record_node(world, seed)}
            for world, seed in CASES}


def environment() -> dict[str, str]:
    """What the digests may depend on besides the code (recorded beside them, for a failure
    message: a different numpy, pymunk or CPU may change the last bits of the physics)."""
    import numba
    import pymunk

    return {"python": platform.python_version(), "machine": platform.machine(),
            "numpy": np.__version__, "numba": numba.__version__, "pymunk": pymunk.version}


def first_difference(expected: dict[str, Any], got: dict[str, Any]) -> list[str]:
    """Where two records part: case, layer, stream, and the first second that differs."""
    out = []
    for case in sorted(set(expected) | set(got)):
        for layer in ("simulator", "node"):
            a = expected.get(case, {}).get(layer, {})
            b = got.get(case, {}).get(layer, {})
            for stream in sorted(set(a) | set(b)):
                sa, sb = a.get(stream), b.get(stream)
                if sa == sb:
                    continue
                if sa is None or sb is None:
                    out.append(f"{case} {layer} {stream}: only in {'this run' if sa is None else 'the fixture'}")
                    continue
                k = next((i for i, (x, y) in enumerate(zip(sa["digests"], sb["digests"], strict=False))
                          if x != y), None)
                when = f"from t <= {CHECKPOINTS[k]:g} s" if k is not None else "in its length"
                out.append(f"{case} {layer} {stream}: differs {when} "
                           f"(count {sa['count']} -> {sb['count']})")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help=f"write {FIXTURE.name}")
    args = ap.parse_args(argv)
    record = record_all()
    if args.write:
        FIXTURE.write_text(json.dumps({"environment": environment(), "seconds": SECONDS,
                                       "cases": record}, indent=1, sort_keys=True) + "\n")
        print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size} bytes)")
        return 0
    expected = json.loads(FIXTURE.read_text())["cases"]
    diff = first_difference(expected, record)
    print("\n".join(diff) if diff else "identical")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())

