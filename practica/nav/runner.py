"""Run one controller on one scenario on the built-in simulator, as fast as the CPU allows.

The run is what a student would do by hand, made repeatable: load the world with the scenario's
seed, put the robot at ``start``, wire the controller (docs/controller_contract.md) onto a node,
publish the goal once as a PoseStamped in "map" on ``goal_pose``, and spin simulated time until
one of:

- ``success``: the robot's true position is within ``tolerance`` of the goal (the first time
  counts: success is latched);
- ``collision``: the simulator's ``collision`` flag for the robot (MVSim: touching, or closer than
  3 cm);
- ``timeout``: ``timeout`` simulated seconds passed;
- ``error``: the controller raised (in ``create_controller`` or in a callback): the message says
  where and what.

A monitor timer (20 Hz, sim time) records the true trajectory and the clearance; the commanded
``cmd_vel`` is recorded as published. See :class:`RunResult` for the metrics.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import math
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from practica.msgs import Bool, PoseStamped, Twist, quaternion_from_yaw
from practica.sim.spec import Pose2D, WorldSpec

from .metrics import near, path_length, polygon_clearance, sign_changes
from .scenario import Scenario, load_scenario

#: |omega| below this (rad/s) is "going straight" for omega_sign_changes
OMEGA_THRESHOLD = 0.05
#: monitor period (s of sim time): trajectory samples, success and clearance checks
MONITOR_PERIOD = 0.05
#: obstacles farther than this from the robot's origin are ignored by the clearance metric (m)
CLEARANCE_HORIZON = 3.0
OUTCOMES = ("success", "collision", "timeout", "error")


@dataclass
class RunResult:
    """One run's outcome and metrics (SI units, simulated seconds).

    - ``time``: when the goal was reached, else when the run ended;
    - ``path_length``: length of the true trajectory; ``path_ratio`` = that / ``straight_line``;
    - ``min_clearance``: the minimum over the run (sampled at 20 Hz) of the distance between the
      chassis polygon and the nearest wall, block or occupied cell (0 on contact);
    - ``final_distance``: from the robot's origin to the goal at the end;
    - ``omega_sign_changes``: sign flips of the commanded omega, ignoring ``|omega| < 0.05 rad/s``;
    - ``trajectory``: (N, 4) rows ``t, x, y, yaw`` of the true pose.
    """

    scenario: str
    controller: str
    outcome: str
    time: float
    path_length: float
    straight_line: float
    path_ratio: float
    min_clearance: float
    final_distance: float
    omega_sign_changes: int
    message: str = ""
    wall_time: float = 0.0
    stalls: int | None = None
    goal: tuple[float, float] = (0.0, 0.0)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scenario_file: str = ""
    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)), repr=False)

    @property
    def success(self) -> bool:
        return self.outcome == "success"

    def to_json(self, trajectory: bool = True) -> dict[str, Any]:
        """A JSON-ready dict (``min_clearance`` of inf becomes None); the trajectory as lists."""
        d = asdict(self)
        d["trajectory"] = self.trajectory.round(4).tolist() if trajectory else None
        if not trajectory:
            del d["trajectory"]
        for k, v in d.items():
            if isinstance(v, float) and not math.isfinite(v):
                d[k] = None
        return d

    def to_json_str(self, trajectory: bool = True) -> str:
        return json.dumps(self.to_json(trajectory))


# --------------------------------------------------------------------------- controllers
def load_controller(name_or_file: str | Path) -> ModuleType:
    """A controller module: a ``.py`` file path (a student's) or an importable module name."""
    s = str(name_or_file)
    path = Path(s).expanduser()
    if s.endswith(".py") or path.is_file():
        if not path.is_file():
            raise FileNotFoundError(f"no such controller file: {path}")
        mod_name = f"_practica_controller_{abs(hash(str(path.resolve())))}"
        spec = importlib.util.spec_from_file_location(mod_name, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import {path} as a Python module")
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            sys.modules.pop(mod_name, None)
            raise
    else:
        module = importlib.import_module(s)
    if not callable(getattr(module, "create_controller", None)):
        raise AttributeError(f"{s} has no create_controller(node, ...) function; see docs/controller_contract.md")
    return module


def controller_label(name_or_file: str | Path) -> str:
    s = str(name_or_file)
    return Path(s).stem if s.endswith(".py") else s.rsplit(".", 1)[-1]


# --------------------------------------------------------------------------- world set-up
def scenario_world(scenario: Scenario) -> WorldSpec:
    """The scenario's world, loaded with its seed, with the first vehicle moved to ``start``."""
    from practica.sim.loader import load_world

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = load_world(scenario.world, seed=scenario.seed)
    if not spec.vehicles:
        raise ValueError(f"{scenario.world}: the world has no vehicle to navigate")
    spec.vehicles[0].init_pose = Pose2D(*scenario.start)
    return spec


class _Obstacles:
    """Static obstacle geometry for the clearance metric: segments and occupied-cell centres."""

    def __init__(self, simulator) -> None:
        self.segments = simulator.physics.static_segment_array()
        cells = []
        self.cell_radius = 0.0
        for grid in simulator.world.grids:
            rows, cols = np.nonzero(grid.occupied())
            cells.append(np.column_stack((grid.x_min + (cols + 0.5) * grid.resolution,
                                          grid.y_min + (rows + 0.5) * grid.resolution)))
            self.cell_radius = max(self.cell_radius, 0.5 * grid.resolution)
        self.cells = np.vstack(cells) if cells else np.zeros((0, 2))
        self.blocks = list(simulator.physics.blocks)  # dynamic ones

    def clearance(self, footprint: np.ndarray, x: float, y: float) -> float:
        segs = near(self.segments, x, y, CLEARANCE_HORIZON) if len(self.segments) else None
        for blk in self.blocks:
            pts = blk.footprint_world()
            edges = np.hstack((pts, np.roll(pts, -1, axis=0)))
            segs = edges if segs is None else np.vstack((segs, edges))
        pts = None
        if len(self.cells):
            c = self.cells
            pts = c[(np.abs(c[:, 0] - x) <= CLEARANCE_HORIZON) & (np.abs(c[:, 1] - y) <= CLEARANCE_HORIZON)]
        return polygon_clearance(footprint, segs, pts, self.cell_radius)


# --------------------------------------------------------------------------- the run
def _origin(exc: BaseException) -> str:
    """`` (at file:line)`` of the innermost frame of ``exc``'s traceback, to point at the bug."""
    tb = exc.__traceback__
    if tb is None:
        return ""
    while tb.tb_next is not None:
        tb = tb.tb_next
    return f" (at {tb.tb_frame.f_code.co_filename}:{tb.tb_lineno})"


def run_scenario(controller: str | Path, scenario: Scenario | str | Path, *,
                 params: dict[str, Any] | None = None) -> RunResult:
    """Run ``controller`` (module name or .py path) on ``scenario``; never raises for controller bugs.

    ``params`` are passed to ``create_controller(..., params=params)`` when given.
    """
    import practica
    from practica.node.errors import CallbackError

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    label = controller_label(controller)
    wall0 = time.perf_counter()
    spec = scenario_world(scenario)
    ctx = practica.connect("sim", world=spec, seed=scenario.seed)
    sim = ctx.sim
    vehicle = sim.vehicle(spec.vehicles[0].name)
    obstacles = _Obstacles(sim.simulator)
    gx, gy = scenario.goal
    state: dict[str, Any] = {"outcome": None, "time": None, "message": ""}
    samples: list[tuple[float, float, float, float]] = []
    omegas: list[float] = []
    min_clear = [math.inf]

    def topic(base: str) -> str:
        return sim.topic(vehicle.name, base).lstrip("/")

    def sample() -> None:
        p = vehicle.pose
        t = ctx.now()
        samples.append((t, p.x, p.y, p.yaw))
        min_clear[0] = min(min_clear[0], obstacles.clearance(vehicle.footprint_world(), p.x, p.y))
        if state["outcome"] is None and math.hypot(p.x - gx, p.y - gy) <= scenario.tolerance:
            state.update(outcome="success", time=t)

    def on_collision(msg: Bool) -> None:
        if msg.data and state["outcome"] is None:
            state.update(outcome="collision", time=ctx.now())

    ctrl = None
    try:
        monitor = ctx.create_node("nav_runner")
        monitor.create_subscription(Bool, topic("collision"), on_collision, 50)
        monitor.create_subscription(Twist, topic("cmd_vel"), lambda m: omegas.append(m.angular.z), 50)
        goal_pub = monitor.create_publisher(PoseStamped, topic("goal_pose"), 10)
        sample()
        try:
            module = load_controller(controller)
            node = ctx.create_node("potential_fields_nav")
            laser = next(iter(vehicle.lasers), "laser1")
            kwargs: dict[str, Any] = dict(laser_topic=topic(laser), pose_topic=topic("base_pose_ground_truth"),
                                          goal_topic=topic("goal_pose"), cmd_topic=topic("cmd_vel"))
            if params is not None:
                kwargs["params"] = params
            ctrl = module.create_controller(node, **kwargs)
            goal = PoseStamped()
            goal.header.frame_id = "map"
            goal.header.stamp = node.get_clock().now().to_msg()
            goal.pose.position.x, goal.pose.position.y = float(gx), float(gy)
            goal.pose.orientation = quaternion_from_yaw(0.0)
            goal_pub.publish(goal)
            monitor.create_timer(MONITOR_PERIOD, sample)
            ctx.spin_until(lambda: state["outcome"] is not None, scenario.timeout)
        except CallbackError as exc:
            state.update(outcome="error", time=ctx.now(), message=f"{exc}{_origin(exc.original)}")
        except Exception as exc:  # noqa: BLE001 - a student's controller failing to load or wire up
            state.update(outcome="error", time=ctx.now(), message=f"{type(exc).__name__}: {exc}{_origin(exc)}")
        if state["outcome"] is None:
            state.update(outcome="timeout", time=ctx.now())
        p = vehicle.pose
        if not samples or samples[-1][0] < ctx.now():
            samples.append((ctx.now(), p.x, p.y, p.yaw))
    finally:
        ctx.shutdown()
    traj = np.asarray(samples, dtype=float).reshape(-1, 4)
    length = path_length(traj[:, 1:3])
    straight = scenario.straight_line
    return RunResult(
        scenario=scenario.name, controller=label, outcome=state["outcome"], time=float(state["time"]),
        path_length=length, straight_line=straight,
        path_ratio=length / straight if straight > 0 else math.nan,
        min_clearance=min_clear[0], final_distance=math.hypot(traj[-1, 1] - gx, traj[-1, 2] - gy),
        omega_sign_changes=sign_changes(omegas, OMEGA_THRESHOLD), message=state["message"],
        wall_time=time.perf_counter() - wall0, stalls=getattr(ctrl, "stalls", None),
        goal=(gx, gy), start=scenario.start, scenario_file=str(scenario.path or ""), trajectory=traj,
    )


__all__ = ["OUTCOMES", "RunResult", "controller_label", "load_controller", "run_scenario", "scenario_world"]
