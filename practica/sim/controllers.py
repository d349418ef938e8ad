"""Motor controllers, named and parameterised as MVSim's (``<controller class=...>``).

A controller turns a set-point into one motor torque per wheel (N m, positive drives the vehicle
forwards) and, for Ackermann vehicles, an equivalent steering angle (rad). It sees the vehicle
only through its wheel-odometry velocity estimate, as MVSim's do (``getVelocityLocalOdoEstimate``:
the velocity the wheel spins imply, not the ground truth), so a slipping wheel fools it as it
would fool a real motor driver.

Differential: ``twist_pid`` (one PID per side on the wheel speed, v_L = v - w d/2,
v_R = v + w d/2), ``twist_ideal`` (imposes the body twist directly, no forces), ``raw`` (torques
as given). Ackermann: ``twist_front_steer_pid`` (steer = atan(L w / v), PID on each front wheel),
``front_steer_pid`` (set-point is speed and steering angle), ``raw`` (front torques and steer),
``twist_ideal``. Parameters: ``KP``, ``KI``, ``KD``, ``N`` (derivative filter), ``max_torque`` (N m),
``V`` / ``W`` (initial set-point, W in rad/s), ``STEER_ANG`` (rad), ``fl_torque`` ... as MVSim.

Two departures from MVSim, both because a real drive behaves so and MVSim's does not:

* **No integrator wind-up against obstacles.** MVSim's PID integrates the speed error without
  bound while a wall holds the wheels still (its back-calculation anti-windup only acts once the
  torque saturates, and is off by default). Pushed into a wall for a few seconds, the integral
  then holds the torque forwards for seconds after the command changes (small_robot: 3 s at
  -0.5 m/s without moving; the car 3.5 s; turning in place, the wound-up side spins the robot at
  twice the commanded rate). Here a wheel whose vehicle is in contact and whose speed is below
  :data:`STALL_SPEED` is *stalled*. A stalled wheel's integral belongs to the command it was
  pushing for: when its set-point changes, or when the integral opposes the error, the integral
  starts again from zero, so backing off, turning in place or sliding away responds exactly as
  from rest. A steady command keeps building it, as in MVSim, so a robot that pushes a movable
  block still reaches the torque the block's ground friction needs.
* **Ackermann set-points the car can follow.** A twist asking for more curvature than the
  steering limit allows (|w/v| > tan(max_steer)/L, or any w at v = 0) is followed at the commanded
  speed with the largest yaw rate the steering allows, w = v tan(max_steer) / L, instead of
  driving the front wheels at the speeds of the impossible twist (which made the car go faster
  than commanded). :func:`feasible_yaw_rate` is that rule.

Everything here runs every physics step, so it uses plain Python floats and no allocations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

DIFFERENTIAL_KINDS = ("differential", "differential_3_wheels", "differential_4_wheels")
ACKERMANN_KINDS = ("ackermann", "ackermann_drivetrain")

STALL_SPEED = 0.05
"""Wheel speed (m/s, odometry estimate) below which a wheel of a vehicle in contact counts as held
by the obstacle (MVSim's own stop threshold is the same 0.05 m/s)."""

SETPOINT_CHANGE = 1e-3
"""Change of a wheel's speed set-point (m/s) that counts as a new command (MVSim's zero threshold)."""


class PID:
    """MVSim's ``PID_Controller`` without the optional reference filter and feed-forward.

    ``u = KP e + KI \\int e dt + D`` with ``D = KD de/dt`` (or a first-order filtered derivative
    when ``N > 0``), clamped to ``[-max_out, max_out]`` when ``max_out > 0``; optional
    back-calculation anti-windup (``Kaw = KI / KP``).
    """

    __slots__ = ("KP", "KI", "KD", "N", "max_out", "antiwindup", "i_state", "d_state",
                 "e_prev", "first", "sp_prev")

    def __init__(self, KP: float, KI: float, KD: float, N: float, max_out: float,  # noqa: N803
                 antiwindup: bool = False) -> None:
        self.KP, self.KI, self.KD, self.N = KP, KI, KD, N
        self.max_out = max_out
        self.antiwindup = antiwindup
        self.reset()

    def reset(self) -> None:
        self.i_state = 0.0
        self.d_state = 0.0
        self.e_prev = 0.0
        self.first = True
        self.sp_prev = 0.0

    def compute_wheel(self, setpoint: float, actual: float, dt: float, stalled: bool) -> float:
        """One update on a wheel speed (m/s): ``stalled`` (an obstacle holds the wheel still)
        drops an integral that belongs to another set-point or opposes the error."""
        err = setpoint - actual
        if stalled and (abs(setpoint - self.sp_prev) > SETPOINT_CHANGE
                        or self.i_state * err < 0.0):
            self.i_state = 0.0
        self.sp_prev = setpoint
        return self.compute(err, dt)

    def compute(self, err: float, dt: float) -> float:
        """One controller update for error ``err`` over ``dt`` seconds; returns the output."""
        p = self.KP * err
        self.i_state += self.KI * err * dt
        d = 0.0
        if self.N > 0.0:
            self.d_state += dt * self.N * (self.KD * err - self.d_state)
            d = self.d_state
        elif not self.first and self.KD != 0.0:
            d = self.KD * (err - self.e_prev) / dt
        self.e_prev = err
        self.first = False
        u = p + self.i_state + d
        m = self.max_out
        if m > 0.0:
            us = m if u > m else (-m if u < -m else u)
            if self.antiwindup and self.KP > 1e-12:
                self.i_state += (self.KI / self.KP) * (us - u) * dt
                u = p + self.i_state + d
                us = m if u > m else (-m if u < -m else u)
            return us
        return u


@dataclass(slots=True)
class DriveGeometry:
    """What a controller needs to know of its vehicle (vehicle frame, metres).

    ``left`` / ``right``: indices of the driven wheels of each side (differential);
    ``track``: lateral distance between the left and right wheel groups; for Ackermann,
    ``wheelbase`` (rear axle to front axle), ``front`` = (FL, FR) indices and ``front_xy`` their
    positions; ``max_steer`` (rad).
    """

    n_wheels: int
    left: list[int] = field(default_factory=list)
    right: list[int] = field(default_factory=list)
    track: float = 1.0
    wheelbase: float = 1.3
    front: tuple[int, int] = (2, 3)
    front_xy: tuple[tuple[float, float], tuple[float, float]] = ((1.3, 1.0), (1.3, -1.0))
    max_steer: float = math.radians(30.0)


class Controller:
    """Base class. ``torques`` (N m per wheel) and ``steer`` (rad) are the outputs of
    :meth:`compute`; ``ideal`` controllers impose the body twist instead (MVSim then skips the
    friction reaction forces)."""

    ideal = False
    accepts_twist = True
    kind = "raw"

    def __init__(self, geo: DriveGeometry, params: dict[str, float]) -> None:
        self.geo = geo
        self.params = params
        self.torques = [0.0] * geo.n_wheels
        self.steer = 0.0
        self.v = float(params.get("V", 0.0))
        self.w = float(params.get("W", 0.0))

    def set_twist(self, v: float, w: float) -> None:
        """Linear (m/s, vehicle x) and angular (rad/s) velocity set-point."""
        self.v = v
        self.w = w

    def compute(self, odo_vx: float, odo_w: float, dt: float,
                blocked: bool = False) -> None:  # pragma: no cover
        """Update ``torques`` / ``steer`` from the odometry velocity (m/s, rad/s) over ``dt`` (s).

        ``blocked``: the vehicle touched something during the last step (see the module notes)."""
        raise NotImplementedError

    def reset(self) -> None:
        self.torques = [0.0] * self.geo.n_wheels
        self.steer = 0.0
        self.v = float(self.params.get("V", 0.0))
        self.w = float(self.params.get("W", 0.0))


def _gains(params: dict[str, float], kp: float, ki: float, kd: float,
           max_torque: float) -> tuple[float, float, float, float, float]:
    return (float(params.get("KP", kp)), float(params.get("KI", ki)), float(params.get("KD", kd)),
            float(params.get("N", 0.0)), float(params.get("max_torque", max_torque)))


class DiffTwistPID(Controller):
    """``twist_pid``: one PID per side on the wheel-speed error, MVSim defaults KP=10,
    max_torque=100 N m. With a zero set-point and the vehicle almost stopped (< 0.05 m/s per
    side) the torques are zero and the PIDs reset; with a zero set-point and the vehicle still
    moving, torques may only brake."""

    kind = "twist_pid"

    def __init__(self, geo: DriveGeometry, params: dict[str, float]) -> None:
        super().__init__(geo, params)
        kp, ki, kd, n, mt = _gains(params, 10.0, 0.0, 0.0, 100.0)
        aw = bool(params.get("enable_antiwindup", 0.0))
        self.pid_l = PID(kp, ki, kd, n, mt, aw)
        self.pid_r = PID(kp, ki, kd, n, mt, aw)
        self.half_track = 0.5 * geo.track

    def reset(self) -> None:
        super().reset()
        self.pid_l.reset()
        self.pid_r.reset()

    def compute(self, odo_vx: float, odo_w: float, dt: float, blocked: bool = False) -> None:
        ht = self.half_track
        sp_l = self.v - self.w * ht
        sp_r = self.v + self.w * ht
        act_l = odo_vx - odo_w * ht
        act_r = odo_vx + odo_w * ht
        zero = abs(sp_l) < 0.001 and abs(sp_r) < 0.001
        if zero and abs(act_l) < 0.05 and abs(act_r) < 0.05:
            tl = tr = 0.0
            self.pid_l.reset()
            self.pid_r.reset()
        else:
            tl = self.pid_l.compute_wheel(sp_l, act_l, dt, blocked and abs(act_l) < STALL_SPEED)
            tr = self.pid_r.compute_wheel(sp_r, act_r, dt, blocked and abs(act_r) < STALL_SPEED)
            if zero:
                tl = (min(0.0, tl) if act_l > 0.0 else max(0.0, tl)) if act_l != 0.0 else tl
                tr = (min(0.0, tr) if act_r > 0.0 else max(0.0, tr)) if act_r != 0.0 else tr
        t = self.torques
        for i in self.geo.left:
            t[i] = tl
        for i in self.geo.right:
            t[i] = tr


class TwistIdeal(Controller):
    """``twist_ideal``: the body twist is set to the set-point every step (no wheel forces); the
    rigid contacts still stop the vehicle at walls. For Ackermann vehicles the front wheels are
    steered to match, for looks and for the odometry estimate."""

    ideal = True
    kind = "twist_ideal"

    def set_twist(self, v: float, w: float) -> None:
        if not self.geo.left and not self.geo.right:  # Ackermann: only curvatures it can steer
            w = feasible_yaw_rate(v, w, self.geo)
        self.v = v
        self.w = w

    def compute(self, odo_vx: float, odo_w: float, dt: float, blocked: bool = False) -> None:
        if len(self.geo.right) == 0 and len(self.geo.left) == 0:  # Ackermann
            self.steer = _steer_for_twist(self.v, self.w, self.geo)


class DiffRaw(Controller):
    """``raw``: motor torques set directly (``torque_left`` / ``torque_right``, N m). Twist
    commands are not understood (MVSim ignores cmd_vel for it too)."""

    accepts_twist = False
    kind = "raw"

    def __init__(self, geo: DriveGeometry, params: dict[str, float]) -> None:
        super().__init__(geo, params)
        self.torque_l = float(params.get("torque_left", 0.0))
        self.torque_r = float(params.get("torque_right", 0.0))

    def set_raw(self, left: float, right: float, steer: float = 0.0) -> None:
        self.torque_l, self.torque_r = left, right

    def compute(self, odo_vx: float, odo_w: float, dt: float, blocked: bool = False) -> None:
        t = self.torques
        for i in self.geo.left:
            t[i] = self.torque_l
        for i in self.geo.right:
            t[i] = self.torque_r


def _steer_for_twist(v: float, w: float, geo: DriveGeometry) -> float:
    """Equivalent (bicycle-model) steering angle for a twist: atan(L w / v), clamped (rad)."""
    if w == 0.0:
        return 0.0
    if v == 0.0:
        return math.copysign(geo.max_steer, w)
    s = math.atan(geo.wheelbase * w / v)
    m = geo.max_steer
    return m if s > m else (-m if s < -m else s)


def feasible_yaw_rate(v: float, w: float, geo: DriveGeometry) -> float:
    """The yaw rate (rad/s) an Ackermann vehicle can hold at speed ``v`` (m/s) when asked for
    ``w``: ``w`` itself when |w| <= |v| tan(max_steer) / L (kinematics: w = v tan(delta) / L),
    else that limit with the sign of ``w v`` (0 at v = 0: a car cannot turn in place)."""
    limit = abs(v) * math.tan(geo.max_steer) / geo.wheelbase
    if abs(w) <= limit:
        return w
    return math.copysign(limit, w)


def front_wheel_angles(steer: float, geo: DriveGeometry) -> tuple[float, float]:
    """Ackermann angles (FL, FR) in rad for an equivalent steering angle, clamped to
    ``max_steer`` (MVSim's ``computeFrontWheelAngles``)."""
    delta = min(abs(steer), geo.max_steer, 0.5 * math.pi - 0.01)
    if delta < 1e-9:
        return 0.0, 0.0
    (xl, yl), (_, yr) = geo.front_xy
    w_l = (yl - yr) / geo.wheelbase
    cot_do = 1.0 / math.tan(delta) + 0.5 * w_l
    cot_di = cot_do - w_l
    inner = math.atan(1.0 / cot_di)
    outer = math.atan(1.0 / cot_do)
    if steer < 0.0:
        return -outer, -inner
    return inner, outer


class AckTwistFrontSteerPID(Controller):
    """``twist_front_steer_pid``: steering from the twist (atan(L w / v)), and one PID per front
    (driven) wheel on its longitudinal speed, desired vs. odometry-estimated."""

    kind = "twist_front_steer_pid"

    def __init__(self, geo: DriveGeometry, params: dict[str, float]) -> None:
        super().__init__(geo, params)
        kp, ki, kd, n, mt = _gains(params, 100.0, 0.0, 0.0, 100.0)
        self.pid_l = PID(kp, ki, kd, n, mt)
        self.pid_r = PID(kp, ki, kd, n, mt)

    def reset(self) -> None:
        super().reset()
        self.pid_l.reset()
        self.pid_r.reset()

    def _front_speeds(self, v: float, w: float, al: float, ar: float) -> tuple[float, float]:
        (xl, yl), (xr, yr) = self.geo.front_xy
        vl = math.cos(al) * (v - w * yl) + math.sin(al) * (w * xl)
        vr = math.cos(ar) * (v - w * yr) + math.sin(ar) * (w * xr)
        return vl, vr

    def compute(self, odo_vx: float, odo_w: float, dt: float, blocked: bool = False) -> None:
        steer = _steer_for_twist(self.v, self.w, self.geo)
        self.steer = steer
        al, ar = front_wheel_angles(steer, self.geo)
        # Wheel set-points of the twist the car can follow (same speed, feasible yaw rate).
        w_sp = feasible_yaw_rate(self.v, self.w, self.geo)
        sp_l, sp_r = self._front_speeds(self.v, w_sp, al, ar)
        act_l, act_r = self._front_speeds(odo_vx, odo_w, al, ar)
        fl, fr = self.geo.front
        t = self.torques
        t[fl] = self.pid_l.compute_wheel(sp_l, act_l, dt, blocked and abs(act_l) < STALL_SPEED)
        t[fr] = self.pid_r.compute_wheel(sp_r, act_r, dt, blocked and abs(act_r) < STALL_SPEED)


class AckFrontSteerPID(AckTwistFrontSteerPID):
    """``front_steer_pid``: set-point is a speed (m/s) and a steering angle (rad,
    ``STEER_ANG``); it runs the twist controller with w = v tan(steer) / L and keeps the commanded
    steering angle (so the wheels turn even at v = 0). ``set_twist`` converts w to a steer."""

    kind = "front_steer_pid"

    def __init__(self, geo: DriveGeometry, params: dict[str, float]) -> None:
        super().__init__(geo, params)
        self.steer_sp = float(params.get("STEER_ANG", 0.0))
        self._set_from_steer()

    def _set_from_steer(self) -> None:
        m = self.geo.max_steer
        self.steer_sp = m if self.steer_sp > m else (-m if self.steer_sp < -m else self.steer_sp)
        self.w = self.v * math.tan(self.steer_sp) / self.geo.wheelbase

    def set_steer(self, v: float, steer: float) -> None:
        """Speed (m/s) and equivalent steering angle (rad) set-point."""
        self.v = v
        self.steer_sp = steer
        self._set_from_steer()

    def set_twist(self, v: float, w: float) -> None:
        self.v = v
        self.steer_sp = _steer_for_twist(v, w, self.geo)
        self._set_from_steer()

    def reset(self) -> None:
        super().reset()
        self.steer_sp = float(self.params.get("STEER_ANG", 0.0))
        self._set_from_steer()

    def compute(self, odo_vx: float, odo_w: float, dt: float, blocked: bool = False) -> None:
        super().compute(odo_vx, odo_w, dt, blocked)
        self.steer = self.steer_sp


class AckRaw(Controller):
    """``raw`` for Ackermann: front torques ``fl_torque`` / ``fr_torque`` (N m) and
    ``steer_ang_deg`` (given here in rad as ``steer``)."""

    accepts_twist = False
    kind = "raw"

    def __init__(self, geo: DriveGeometry, params: dict[str, float]) -> None:
        super().__init__(geo, params)
        self.torque_l = float(params.get("fl_torque", 0.0))
        self.torque_r = float(params.get("fr_torque", 0.0))
        self.steer_sp = float(params.get("steer_ang", params.get("STEER_ANG", 0.0)))

    def set_raw(self, left: float, right: float, steer: float = 0.0) -> None:
        self.torque_l, self.torque_r, self.steer_sp = left, right, steer

    def compute(self, odo_vx: float, odo_w: float, dt: float, blocked: bool = False) -> None:
        fl, fr = self.geo.front
        self.torques[fl] = self.torque_l
        self.torques[fr] = self.torque_r
        m = self.geo.max_steer
        self.steer = m if self.steer_sp > m else (-m if self.steer_sp < -m else self.steer_sp)


def make_controller(dynamics_kind: str, kind: str, geo: DriveGeometry,
                    params: dict[str, float]) -> Controller:
    """The controller for a dynamics class and an MVSim controller class name.

    Raises ``ValueError`` naming the valid choices for an unknown combination.
    """
    k = (kind or "raw").strip().lower()
    if dynamics_kind in ACKERMANN_KINDS:
        table: dict[str, type[Controller]] = {
            "twist_front_steer_pid": AckTwistFrontSteerPID,
            "front_steer_pid": AckFrontSteerPID,
            "raw": AckRaw,
            "twist_ideal": TwistIdeal,
        }
    else:
        table = {"twist_pid": DiffTwistPID, "twist_ideal": TwistIdeal, "raw": DiffRaw}
    try:
        cls = table[k]
    except KeyError:
        raise ValueError(
            f"controller class {kind!r} is not available for dynamics {dynamics_kind!r}; "
            f"use one of {sorted(table)}"
        ) from None
    return cls(geo, dict(params))
