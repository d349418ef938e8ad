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

Split: the classes below hold what a world file says (kind, gains) and the set-points a user
writes (``set_twist``, ``set_steer``, ``set_raw``), as small float arrays; once the vehicle joins
a :class:`~practica.sim.fleet.Fleet` those arrays are rows of the fleet's arrays. The control laws
themselves are the compiled functions at the end (:func:`control_step` and its helpers), which
the fleet kernel calls for every vehicle in one pass per physics step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

DIFFERENTIAL_KINDS = ("differential", "differential_3_wheels", "differential_4_wheels")
ACKERMANN_KINDS = ("ackermann", "ackermann_drivetrain")

STALL_SPEED = 0.05
"""Wheel speed (m/s, odometry estimate) below which a wheel of a vehicle in contact counts as held
by the obstacle (MVSim's own stop threshold is the same 0.05 m/s)."""

SETPOINT_CHANGE = 1e-3
"""Change of a wheel's speed set-point (m/s) that counts as a new command (MVSim's zero threshold)."""

# Controller codes (what the fleet kernel switches on).
K_DIFF_RAW = 0
K_DIFF_TWIST_PID = 1
K_TWIST_IDEAL = 2
K_ACK_TWIST_FRONT_STEER_PID = 3
K_ACK_FRONT_STEER_PID = 4
K_ACK_RAW = 5

# Set-point row: v (m/s), w (rad/s), steer (rad), raw torque left/FL, right/FR (N m).
SP_V, SP_W, SP_STEER, SP_RAW_L, SP_RAW_R = range(5)
SP_SIZE = 5
# Gains row: KP, KI, KD, N, max_out, antiwindup (0/1).
GAINS_SIZE = 6
# PID state row, two PIDs (left/FL, right/FR): integral, filtered derivative, previous error,
# first-call flag, previous set-point.
PID_SIZE = 5
STATE_SIZE = 2 * PID_SIZE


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

    @property
    def is_ackermann(self) -> bool:
        return not self.left and not self.right


class Controller:
    """Base class: the controller's kind, gains and set-point (see the module docstring).

    ``setpoint`` (:data:`SP_SIZE` floats) and ``state`` (:data:`STATE_SIZE` floats) are what the
    compiled control law reads and writes; ``ideal`` controllers impose the body twist instead of
    wheel torques (MVSim then skips the friction reaction forces).
    """

    ideal = False
    accepts_twist = True
    kind = "raw"
    code = K_DIFF_RAW
    default_gains = (0.0, 0.0, 0.0, 0.0)  # KP, KI, KD, max_torque

    def __init__(self, geo: DriveGeometry, params: dict[str, float]) -> None:
        self.geo = geo
        self.params = params
        kp, ki, kd, mt = self.default_gains
        self.gains = np.array([float(params.get("KP", kp)), float(params.get("KI", ki)),
                               float(params.get("KD", kd)), float(params.get("N", 0.0)),
                               float(params.get("max_torque", mt)),
                               1.0 if params.get("enable_antiwindup", 0.0) else 0.0])
        self.setpoint = np.zeros(SP_SIZE)
        self.state = np.zeros(STATE_SIZE)
        self.reset()

    def bind(self, setpoint_row: np.ndarray, state_row: np.ndarray) -> None:
        """Move the set-point and state into rows of the fleet's arrays (values kept)."""
        setpoint_row[:] = self.setpoint
        state_row[:] = self.state
        self.setpoint = setpoint_row
        self.state = state_row

    @property
    def v(self) -> float:
        """Linear velocity set-point (m/s)."""
        return float(self.setpoint[SP_V])

    @property
    def w(self) -> float:
        """Angular velocity set-point (rad/s)."""
        return float(self.setpoint[SP_W])

    def set_twist(self, v: float, w: float) -> None:
        """Linear (m/s, vehicle x) and angular (rad/s) velocity set-point."""
        self.setpoint[SP_V] = v
        self.setpoint[SP_W] = w

    def reset(self) -> None:
        """Initial set-point (``V``, ``W`` parameters) and PIDs at rest."""
        self.setpoint[:] = 0.0
        self.setpoint[SP_V] = float(self.params.get("V", 0.0))
        self.setpoint[SP_W] = float(self.params.get("W", 0.0))
        self.state[:] = 0.0
        self.state[3] = self.state[PID_SIZE + 3] = 1.0  # first call


class DiffTwistPID(Controller):
    """``twist_pid``: one PID per side on the wheel-speed error, MVSim defaults KP=10,
    max_torque=100 N m. With a zero set-point and the vehicle almost stopped (< 0.05 m/s per
    side) the torques are zero and the PIDs reset; with a zero set-point and the vehicle still
    moving, torques may only brake."""

    kind = "twist_pid"
    code = K_DIFF_TWIST_PID
    default_gains = (10.0, 0.0, 0.0, 100.0)


class TwistIdeal(Controller):
    """``twist_ideal``: the body twist is set to the set-point every step (no wheel forces); the
    rigid contacts still stop the vehicle at walls. For Ackermann vehicles the front wheels are
    steered to match, and the yaw rate is limited to what the steering allows."""

    ideal = True
    kind = "twist_ideal"
    code = K_TWIST_IDEAL

    def set_twist(self, v: float, w: float) -> None:
        if self.geo.is_ackermann:
            w = feasible_yaw_rate(v, w, self.geo.wheelbase, self.geo.max_steer)
        super().set_twist(v, w)


class DiffRaw(Controller):
    """``raw``: motor torques set directly (``torque_left`` / ``torque_right``, N m). Twist
    commands are not understood (MVSim ignores cmd_vel for it too)."""

    accepts_twist = False
    kind = "raw"
    code = K_DIFF_RAW

    def set_raw(self, left: float, right: float, steer: float = 0.0) -> None:
        self.setpoint[SP_RAW_L] = left
        self.setpoint[SP_RAW_R] = right

    def reset(self) -> None:
        super().reset()
        self.setpoint[SP_RAW_L] = float(self.params.get("torque_left", 0.0))
        self.setpoint[SP_RAW_R] = float(self.params.get("torque_right", 0.0))


class AckTwistFrontSteerPID(Controller):
    """``twist_front_steer_pid``: steering from the twist (atan(L w / v)), and one PID per front
    (driven) wheel on its longitudinal speed, desired vs. odometry-estimated."""

    kind = "twist_front_steer_pid"
    code = K_ACK_TWIST_FRONT_STEER_PID
    default_gains = (100.0, 0.0, 0.0, 100.0)


class AckFrontSteerPID(AckTwistFrontSteerPID):
    """``front_steer_pid``: set-point is a speed (m/s) and a steering angle (rad,
    ``STEER_ANG``); it runs the twist controller with w = v tan(steer) / L and keeps the commanded
    steering angle (so the wheels turn even at v = 0). ``set_twist`` converts w to a steer."""

    kind = "front_steer_pid"
    code = K_ACK_FRONT_STEER_PID

    def set_steer(self, v: float, steer: float) -> None:
        """Speed (m/s) and equivalent steering angle (rad) set-point."""
        m = self.geo.max_steer
        steer = m if steer > m else (-m if steer < -m else steer)
        self.setpoint[SP_V] = v
        self.setpoint[SP_STEER] = steer
        self.setpoint[SP_W] = v * math.tan(steer) / self.geo.wheelbase

    def set_twist(self, v: float, w: float) -> None:
        self.set_steer(v, steer_for_twist(v, w, self.geo.wheelbase, self.geo.max_steer))

    def reset(self) -> None:
        super().reset()
        self.set_steer(self.v, float(self.params.get("STEER_ANG", 0.0)))


class AckRaw(Controller):
    """``raw`` for Ackermann: front torques ``fl_torque`` / ``fr_torque`` (N m) and
    ``steer_ang_deg`` (given here in rad as ``steer``)."""

    accepts_twist = False
    kind = "raw"
    code = K_ACK_RAW

    def set_raw(self, left: float, right: float, steer: float = 0.0) -> None:
        self.setpoint[SP_RAW_L] = left
        self.setpoint[SP_RAW_R] = right
        self.setpoint[SP_STEER] = steer

    def reset(self) -> None:
        super().reset()
        self.set_raw(float(self.params.get("fl_torque", 0.0)),
                     float(self.params.get("fr_torque", 0.0)),
                     float(self.params.get("steer_ang", self.params.get("STEER_ANG", 0.0))))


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


# ---------------------------------------------------------------------------------------------
# Compiled control laws (called by the fleet kernel; plain floats and array rows)
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def steer_for_twist(v, w, wheelbase, max_steer):
    """Equivalent (bicycle-model) steering angle for a twist: atan(L w / v), clamped (rad)."""
    if w == 0.0:
        return 0.0
    if v == 0.0:
        return math.copysign(max_steer, w)
    s = math.atan(wheelbase * w / v)
    return max_steer if s > max_steer else (-max_steer if s < -max_steer else s)


@njit(cache=True)
def feasible_yaw_rate(v, w, wheelbase, max_steer):
    """The yaw rate (rad/s) an Ackermann vehicle can hold at speed ``v`` (m/s) when asked for
    ``w``: ``w`` itself when |w| <= |v| tan(max_steer) / L (kinematics: w = v tan(delta) / L),
    else that limit with the sign of ``w`` (0 at v = 0: a car cannot turn in place)."""
    limit = abs(v) * math.tan(max_steer) / wheelbase
    if abs(w) <= limit:
        return w
    return math.copysign(limit, w)


@njit(cache=True)
def front_wheel_angles(steer, wheelbase, max_steer, y_left, y_right):
    """Ackermann angles (FL, FR) in rad for an equivalent steering angle, clamped to
    ``max_steer`` (MVSim's ``computeFrontWheelAngles``)."""
    delta = min(abs(steer), max_steer, 0.5 * math.pi - 0.01)
    if delta < 1e-9:
        return 0.0, 0.0
    w_l = (y_left - y_right) / wheelbase
    cot_do = 1.0 / math.tan(delta) + 0.5 * w_l
    cot_di = cot_do - w_l
    inner = math.atan(1.0 / cot_di)
    outer = math.atan(1.0 / cot_do)
    if steer < 0.0:
        return -outer, -inner
    return inner, outer


@njit(cache=True)
def pid_reset(state, base):
    state[base] = 0.0
    state[base + 1] = 0.0
    state[base + 2] = 0.0
    state[base + 3] = 1.0
    state[base + 4] = 0.0


@njit(cache=True)
def pid_update(gains, state, base, setpoint, actual, dt, stalled):
    """MVSim's ``PID_Controller::compute`` on a wheel speed (m/s) -> torque (N m).

    ``u = KP e + KI \\int e dt + D`` with ``D = KD de/dt`` (or a first-order filtered derivative
    when ``N > 0``), clamped to ``[-max_out, max_out]`` when ``max_out > 0``, optional
    back-calculation anti-windup (``Kaw = KI / KP``). ``stalled`` (an obstacle holds the wheel
    still) drops an integral that belongs to another set-point or opposes the error.
    """
    kp = gains[0]
    ki = gains[1]
    kd = gains[2]
    n = gains[3]
    m = gains[4]
    err = setpoint - actual
    if stalled and (abs(setpoint - state[base + 4]) > SETPOINT_CHANGE
                    or state[base] * err < 0.0):
        state[base] = 0.0
    state[base + 4] = setpoint
    p = kp * err
    state[base] += ki * err * dt
    d = 0.0
    if n > 0.0:
        state[base + 1] += dt * n * (kd * err - state[base + 1])
        d = state[base + 1]
    elif state[base + 3] == 0.0 and kd != 0.0:
        d = kd * (err - state[base + 2]) / dt
    state[base + 2] = err
    state[base + 3] = 0.0
    u = p + state[base] + d
    if m > 0.0:
        us = m if u > m else (-m if u < -m else u)
        if gains[5] != 0.0 and kp > 1e-12:
            state[base] += (ki / kp) * (us - u) * dt
            u = p + state[base] + d
            us = m if u > m else (-m if u < -m else u)
        return us
    return u


@njit(cache=True)
def _front_speed(v, w, angle, x, y):
    """Longitudinal speed (m/s) of a wheel at (x, y) turned ``angle`` for body twist (v, w)."""
    return math.cos(angle) * (v - w * y) + math.sin(angle) * (w * x)


@njit(cache=True)
def control_step(code, gains, setpoint, state, ack, odo_v, odo_w, dt, blocked, out):
    """One controller update. ``ack`` = (half_track or wheelbase, max_steer, FL x, FL y, FR x,
    FR y); ``odo_v``, ``odo_w``: the wheel-odometry twist (m/s, rad/s). Writes
    ``out[0:2]`` = torques (N m) of the left/FL and right/FR driven wheels and ``out[2]`` = the
    equivalent steering angle (rad, Ackermann)."""
    v = setpoint[SP_V]
    w = setpoint[SP_W]
    out[2] = 0.0
    if code == K_DIFF_RAW:
        out[0] = setpoint[SP_RAW_L]
        out[1] = setpoint[SP_RAW_R]
    elif code == K_DIFF_TWIST_PID:
        ht = ack[0]
        sp_l = v - w * ht
        sp_r = v + w * ht
        act_l = odo_v - odo_w * ht
        act_r = odo_v + odo_w * ht
        zero = abs(sp_l) < 0.001 and abs(sp_r) < 0.001
        if zero and abs(act_l) < 0.05 and abs(act_r) < 0.05:
            out[0] = 0.0
            out[1] = 0.0
            pid_reset(state, 0)
            pid_reset(state, PID_SIZE)
        else:
            tl = pid_update(gains, state, 0, sp_l, act_l, dt, blocked and abs(act_l) < STALL_SPEED)
            tr = pid_update(gains, state, PID_SIZE, sp_r, act_r, dt,
                            blocked and abs(act_r) < STALL_SPEED)
            if zero:
                if act_l > 0.0:
                    tl = min(0.0, tl)
                elif act_l < 0.0:
                    tl = max(0.0, tl)
                if act_r > 0.0:
                    tr = min(0.0, tr)
                elif act_r < 0.0:
                    tr = max(0.0, tr)
            out[0] = tl
            out[1] = tr
    elif code == K_TWIST_IDEAL:
        out[0] = 0.0
        out[1] = 0.0
        if ack[1] > 0.0:  # Ackermann: steer to match (looks, odometry)
            out[2] = steer_for_twist(v, w, ack[0], ack[1])
    elif code == K_ACK_RAW:
        out[0] = setpoint[SP_RAW_L]
        out[1] = setpoint[SP_RAW_R]
        ms = ack[1]
        st = setpoint[SP_STEER]
        out[2] = ms if st > ms else (-ms if st < -ms else st)
    else:  # K_ACK_TWIST_FRONT_STEER_PID, K_ACK_FRONT_STEER_PID
        wb = ack[0]
        ms = ack[1]
        steer = steer_for_twist(v, w, wb, ms)
        al, ar = front_wheel_angles(steer, wb, ms, ack[3], ack[5])
        # wheel set-points of the twist the car can follow (same speed, feasible yaw rate)
        w_sp = feasible_yaw_rate(v, w, wb, ms)
        sp_l = _front_speed(v, w_sp, al, ack[2], ack[3])
        sp_r = _front_speed(v, w_sp, ar, ack[4], ack[5])
        act_l = _front_speed(odo_v, odo_w, al, ack[2], ack[3])
        act_r = _front_speed(odo_v, odo_w, ar, ack[4], ack[5])
        out[0] = pid_update(gains, state, 0, sp_l, act_l, dt, blocked and abs(act_l) < STALL_SPEED)
        out[1] = pid_update(gains, state, PID_SIZE, sp_r, act_r, dt,
                            blocked and abs(act_r) < STALL_SPEED)
        out[2] = setpoint[SP_STEER] if code == K_ACK_FRONT_STEER_PID else steer
