"""Wheel-ground friction as MVSim's ``DefaultFriction`` models it, for the wheels of one vehicle.

Per wheel, in the wheel's own frame (``FrictionModels/DefaultFriction.cpp``):

* it carries its *partial mass* (chassis mass / number of wheels + its own mass) and can exert at
  most ``mu * partial_mass * g`` along each of its axes (friction box, not circle);
* **lateral**: the force that cancels the wheel's side-slip velocity within one step,
  ``-v_lat * partial_mass / dt``, capped (the gain is scaled down when the wheel layout would make
  the sum of these one-step corrections overshoot in yaw, see
  :func:`practica.sim.vehicles.lateral_gain_scale`);
* **longitudinal**: with motor torque ``tau``, shaft damping ``C_damping * omega_w`` and rolling
  resistance ``C_rr * N * R * tanh(100 omega_w)``, the ground force is the one that makes the wheel
  roll without slipping this step, ``F = (tau_eff - I_w (v_lon / R - omega_w) / dt) / R``, capped at
  ``mu N``; the spin then integrates ``I_w d omega_w / dt = tau_eff - R F``. Past the cap the wheel
  spins (or locks).

Compiled with numba; the fleet kernel calls it for every vehicle (rows of the fleet's wheel array,
columns as :mod:`practica.sim.fleet` lays them out).
"""

from __future__ import annotations

import math

from numba import njit

# Wheel row columns (see practica.sim.fleet): kept here as literals for the compiled code.
_PX, _PY, _R, _INV_R, _IYY, _INV_I, _FMAX, _KLAT, _TRR, _COS, _SIN, _SPIN, _TORQUE = range(13)


@njit(cache=True)
def wheel_forces(wheels, w0, w1, vcx, vcy, w, c_damp, dt):
    """Sum of the ground forces (vehicle frame, N) and their torque about the centre of gravity
    (N m) of wheels ``w0:w1``, for the centre-of-gravity velocity (vcx, vcy) (vehicle frame, m/s)
    and yaw rate ``w`` (rad/s); advances each wheel's spin by ``dt``."""
    inv_dt = 1.0 / dt
    fx_t = 0.0
    fy_t = 0.0
    tq = 0.0
    for k in range(w0, w1):
        px = wheels[k, _PX]
        py = wheels[k, _PY]
        r = wheels[k, _R]
        inv_r = wheels[k, _INV_R]
        fmax = wheels[k, _FMAX]
        cy = wheels[k, _COS]
        sy = wheels[k, _SIN]
        ux = vcx - w * py
        uy = vcy + w * px
        v_lon = cy * ux + sy * uy
        v_lat = cy * uy - sy * ux
        f_lat = -v_lat * wheels[k, _KLAT] * inv_dt
        if f_lat > fmax:
            f_lat = fmax
        elif f_lat < -fmax:
            f_lat = -fmax
        om = wheels[k, _SPIN]
        t_eff = wheels[k, _TORQUE] - c_damp * om
        t_rr = wheels[k, _TRR]
        if t_rr > 0.0 and abs(om) > 1e-4:
            t_eff -= t_rr * math.tanh(om * 100.0)
        f_lon = (t_eff - wheels[k, _IYY] * (v_lon * inv_r - om) * inv_dt) * inv_r
        if f_lon > fmax:
            f_lon = fmax
        elif f_lon < -fmax:
            f_lon = -fmax
        wheels[k, _SPIN] = om + (t_eff - r * f_lon) * wheels[k, _INV_I] * dt
        fx = cy * f_lon - sy * f_lat
        fy = sy * f_lon + cy * f_lat
        fx_t += fx
        fy_t += fy
        tq += px * fy - py * fx
    return fx_t, fy_t, tq
