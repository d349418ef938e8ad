"""The simulator: a world, its vehicles and sensors, stepped by a deterministic clock.

``Simulator(world, seed=...)`` builds the pymunk space (:mod:`practica.sim.physics`), one
:class:`~practica.sim.vehicles.Vehicle` per ``VehicleSpec`` and one sensor model per sensor spec
(:class:`~practica.sim.laser.LaserScanner` for ``laser``, :class:`~practica.sim.imu.ImuSensor`
for ``imu``), each with one scheduling slot. :meth:`Simulator.step` advances one physics
step of ``dt = world.physics_timestep()`` seconds:

1. the fleet (:mod:`practica.sim.fleet`) runs every vehicle's controller and wheel forces (or
   imposed twist) in one compiled pass and writes them into the bodies;
2. Chipmunk steps once (contacts, joints, integration);
3. the fleet reads every body back, integrates the odometries and latches the collision flags;
4. grid colliders follow the moving objects (rebuilt only after a margin of travel);
5. the sensors that are due measure: the lasers all in one compiled call (:class:`ScanEvent`),
   the IMUs from the vehicle state (:class:`~practica.sim.imu.ImuEvent`); the events are returned.

Time is ``step_count * dt`` exactly (an integer counter, no accumulated rounding). A sensor with
period ``T`` measures at the end of the first step (``t = dt``) and then at the end of the first
step with ``t >= dt + k T`` for k = 1, 2, ...; its stamp is that step's time.

Determinism: a ``numpy.random.SeedSequence(seed)`` is spawned into one child per vehicle (odometry
multiplier draws), then one per laser, then one per other sensor, each group in world order, each
child feeding its own ``Generator(PCG64(child))``. Lasers come before every other kind so that
adding an IMU (or any new kind) leaves every laser's noise bit-identical. Same world, seed and
commands give bit-identical poses and measurements; :meth:`Simulator.reset` rebuilds everything
from the same seed.

Adding a sensor kind: a model class with the sensor's state, built in :meth:`Simulator._build`
from its spec, measured in :meth:`Simulator._measure_others`, returning its own event type.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import fleet as fl
from .imu import ImuEvent, ImuSensor
from .laser import LaserBatch, LaserScanner
from .physics import PhysicsWorld
from .raycast import SegmentSet, StaticScene
from .spec import ImuSpec, LaserSpec, Pose2D, SensorSpec, WorldSpec
from .vehicles import Vehicle

_FAR = 1.0e12  # where a vehicle's own footprint is parked while it scans (never hit)


class ScanEvent(NamedTuple):
    """One laser scan: vehicle and sensor names, stamp (s, sim time), float32 ranges (m)."""

    vehicle: str
    sensor: str
    stamp: float
    ranges: np.ndarray


#: What a step returns: one event per sensor that measured in it.
SensorEvent = ScanEvent | ImuEvent


class _SensorSlot:
    """One sensor's schedule: when it is next due, and the model that measures."""

    __slots__ = ("vehicle", "vi", "name", "model", "is_laser", "next_step", "period", "k",
                 "index")

    def __init__(self, vehicle: Vehicle, vi: int, model: LaserScanner | ImuSensor) -> None:
        self.vehicle = vehicle
        self.vi = vi
        self.name = model.spec.name
        self.model = model
        self.is_laser = isinstance(model, LaserScanner)
        self.period = float(model.spec.period)
        self.k = 0
        self.next_step = 1
        self.index = 0  # among the lasers (the compiled batch's numbering); unused for others

    @property
    def scanner(self) -> LaserScanner:
        """The laser model (laser slots only)."""
        return self.model  # type: ignore[return-value]


class Simulator:
    """A world in motion. See the module docstring for the step order and timing rules.

    Attributes:
        world: the spec this simulator was built from.
        dt: physics step (s).
        time: simulated time (s) = ``step_count * dt``.
        vehicles: by name, in world order.
        scene: static geometry for the lasers (grids, walls, static blocks).
    """

    def __init__(self, world: WorldSpec, *, seed: int | None = None) -> None:
        self.world = world
        self.seed = int(world.seed if seed is None else seed)
        self.dt = float(world.physics_timestep())
        if not (self.dt > 0.0 and math.isfinite(self.dt)):
            raise ValueError(f"physics timestep must be a positive number of seconds, got {self.dt}")
        self.scene: StaticScene | None = None
        self._masks = [g.occupied() for g in world.grids]
        names = [v.name for v in world.vehicles]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"vehicle names must be unique, repeated: {sorted(dup)}")
        self.vehicles: dict[str, Vehicle] = {}
        for i, vs in enumerate(world.vehicles):
            self.vehicles[vs.name] = Vehicle(vs, index=i, dt=self.dt, gravity=world.gravity)
        self._build()

    # ------------------------------------------------------------------ building
    def _build(self) -> None:
        world = self.world
        self.step_count = 0
        self.time = 0.0
        self.physics = PhysicsWorld(world, self.dt, self._masks)
        if self.scene is None:  # static geometry never changes: prepare it once
            groups = self.physics.static_segments
            self.scene = StaticScene(world.grids,
                                     SegmentSet.from_groups(groups) if groups else None)
        vlist = list(self.vehicles.values())
        ss = np.random.SeedSequence(self.seed)
        n_lasers = sum(len(v.spec.lasers) for v in vlist)
        n_sensors = sum(len(v.spec.sensors) for v in vlist)
        children = ss.spawn(len(vlist) + n_sensors)
        ci = 0
        for v in vlist:
            odo_rng = np.random.Generator(np.random.PCG64(children[ci]))
            ci += 1
            v._attach(self.physics.space, self.physics.on_touch, odo_rng)
        grids = self.physics.grids
        windows = np.zeros((len(vlist), fl.WIN_COLS))
        self.fleet = fl.Fleet(vlist, self.physics.space, self.dt, windows)
        for i, v in enumerate(vlist):
            v._grid_index = grids.track(v.radius, v.max_speed * self.dt)
            self._follow(i, v)
        # Streams: vehicles, then lasers, then the other kinds (see the module docstring).
        laser_ci, other_ci = ci, ci + n_lasers
        self._slots: list[_SensorSlot] = []
        for vi, v in enumerate(vlist):
            v.lasers.clear()
            v.imus.clear()
            v.last_scans.clear()
            v.last_imu.clear()
            for spec in v.spec.sensors:
                if isinstance(spec, LaserSpec):
                    rng = np.random.Generator(np.random.PCG64(children[laser_ci]))
                    laser_ci += 1
                else:
                    rng = np.random.Generator(np.random.PCG64(children[other_ci]))
                    other_ci += 1
                model = self._make_sensor(spec, rng)
                if isinstance(model, LaserScanner):
                    v.lasers[spec.name] = model
                else:
                    v.imus[spec.name] = model
                self._slots.append(_SensorSlot(v, vi, model))
        self.physics.update_blocks_grid()
        # Moving obstacles the lasers see: one culling group per vehicle chassis, then one per
        # dynamic block; rewritten in place before the scans of a step.
        groups_dyn = [np.zeros((len(v._edges_local), 4)) for v in vlist]
        groups_dyn += [np.zeros((len(b.footprint), 4)) for b in self.physics.blocks]
        self._dyn = SegmentSet.from_groups(groups_dyn) if groups_dyn else SegmentSet.empty()
        n_vehicle_edges = sum(len(v._edges_local) for v in vlist)
        self._veh_edges_local = (np.vstack([v._edges_local for v in vlist]) if vlist
                                 else np.zeros((0, 4)))
        self._veh_edge_owner = np.repeat(np.arange(len(vlist), dtype=np.int64),
                                         [len(v._edges_local) for v in vlist]).astype(np.int64)
        self._n_vehicle_edges = n_vehicle_edges
        st = self._dyn.starts
        self._dyn_rows = [(int(st[i]), int(st[i + 1])) for i in range(len(groups_dyn))]
        laser_slots = [s for s in self._slots if s.is_laser]
        for k, slot in enumerate(laser_slots):
            slot.index = k
        self._lasers = LaserBatch([s.scanner for s in laser_slots], [s.vi for s in laser_slots],
                                  [s.vi for s in laser_slots])
        self._imu_slots = [s for s in self._slots if not s.is_laser]
        self._vlist = vlist
        self._inv_dt = 1.0 / self.dt
        self._has_blocks = bool(self.physics.blocks)
        self._next_scan = min((s.next_step for s in self._slots), default=math.inf)
        self._next_imu = min((s.next_step for s in self._imu_slots), default=math.inf)

    def _make_sensor(self, spec: SensorSpec, rng: np.random.Generator) -> LaserScanner | ImuSensor:
        """The model of one sensor spec: the one place that maps a sensor kind to its model."""
        if isinstance(spec, LaserSpec):
            return LaserScanner(spec, rng)
        if isinstance(spec, ImuSpec):
            return ImuSensor(spec, rng, self.world.gravity)
        raise ValueError(f"sensor {spec.name!r}: kind {spec.kind!r} is not simulated")

    def _follow(self, i: int, v: Vehicle) -> None:
        """Rebuild vehicle ``i``'s grid colliders around it if due; keep the fleet's copy."""
        grids = self.physics.grids
        grids.update(v._grid_index, v._x, v._y)
        self.fleet.windows[i] = grids.window(v._grid_index)

    def reset(self) -> None:
        """Back to the initial state with the same seed: the same commands replay identically.
        Vehicle objects are kept (their lasers are new scanners with re-seeded generators)."""
        self._build()
        for v in self._vlist:
            v._warned.clear()

    def set_pose(self, vehicle: str, pose: Pose2D) -> None:
        """Teleport ``vehicle`` to ``pose`` (at rest), with the grid colliders around it rebuilt."""
        v = self.vehicles[vehicle]
        v.set_pose(pose)
        self._follow(self._vlist.index(v), v)

    # ------------------------------------------------------------------ stepping
    def step(self) -> list[SensorEvent]:
        """Advance one physics step; returns the measurements that became due in it (scans
        first, then the other sensors, each in world order)."""
        fleet = self.fleet
        if self.step_count + 1 >= self._next_imu:
            t_before = self.time
            for slot in self._imu_slots:  # the velocity the IMUs due next differentiate
                if self.step_count + 1 >= slot.next_step:
                    slot.model.remember(slot.vehicle.origin_velocity_world(), t_before)
        fleet.pre_step()
        fleet.step_space()
        self.step_count += 1
        n = self.step_count
        self.time = n * self.dt
        if fleet.read_state():
            vlist = self._vlist
            for i in np.flatnonzero(fleet.due):
                self._follow(int(i), vlist[i])
        if self._has_blocks:
            self.physics.update_blocks_grid()
        if n < self._next_scan:
            return []
        due = [s for s in self._slots if n >= s.next_step]
        t = self.time
        lasers = [s for s in due if s.is_laser]
        events: list[SensorEvent] = []
        if lasers:
            self._refresh_dynamic()
            events.extend(self._scan_all(lasers, t))
        if len(lasers) < len(due):
            events.extend(self._measure_others([s for s in due if not s.is_laser], t))
        dt = self.dt
        for slot in due:
            slot.k += 1
            # first scan at step 1, then the first step at or after dt + k*period
            slot.next_step = max(n + 1, 1 + math.ceil(slot.k * slot.period / dt - 1e-9))
        self._next_scan = min(s.next_step for s in self._slots)
        self._next_imu = min((s.next_step for s in self._imu_slots), default=math.inf)
        return events

    def run(self, duration: float) -> list[SensorEvent]:
        """Step for ``duration`` seconds of sim time (rounded to whole steps); all measurements."""
        steps = int(round(float(duration) / self.dt))
        events: list[SensorEvent] = []
        step = self.step
        for _ in range(steps):
            ev = step()
            if ev:
                events.extend(ev)
        return events

    # ------------------------------------------------------------------ lasers
    def _refresh_dynamic(self) -> None:
        segs = self._dyn.segments
        ne = self._n_vehicle_edges
        fl.fleet_edges(self.fleet.state, self._veh_edges_local, self._veh_edge_owner, segs[:ne])
        nv = len(self._vlist)
        for blk, (a, b) in zip(self.physics.blocks, self._dyn_rows[nv:], strict=True):
            pts = blk.footprint_world()
            segs[a:b, 0:2] = pts
            segs[a:b, 2:4] = np.roll(pts, -1, axis=0)
        self._dyn.refresh()

    def _measure_others(self, due: list[_SensorSlot], stamp: float) -> list[ImuEvent]:
        """The due sensors other than lasers (IMUs), from the vehicles' state after the step."""
        events = []
        for slot in due:
            v = slot.vehicle
            _, _, th, _, _, w = v._st[:6].tolist()
            ev = slot.model.measure(v.name, th, w, v.origin_velocity_world(), stamp)
            v.last_imu[slot.name] = ev
            events.append(ev)
        return events

    def _scan_all(self, due: list[_SensorSlot], stamp: float) -> list[ScanEvent]:
        """Every due scan in one compiled call; each vehicle's own chassis is not seen (its
        group in the dynamic segments is skipped)."""
        ranges = self._lasers.scan([s.index for s in due], self.fleet.state, self.scene,
                                   self._dyn)
        events = []
        for slot, r in zip(due, ranges, strict=True):
            ev = ScanEvent(slot.vehicle.name, slot.name, stamp, r)
            slot.vehicle.last_scans[slot.name] = ev
            events.append(ev)
        return events
