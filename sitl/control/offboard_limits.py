"""Offboard trajectory setpoints limited as PX4's position control limits every mode's:
horizontal speed to MPC_XY_VEL_MAX, climb and descent rates to MPC_Z_VEL_MAX_UP/DN,
horizontal acceleration to MPC_ACC_HOR_MAX, vertical to MPC_ACC_UP_MAX/MPC_ACC_DOWN_MAX
(NED: up is -z). An acceleration-only setpoint cannot push the vehicle past those speeds
either: the part of the acceleration that would is dropped. Positions need no limit (the
velocity they ask for is limited by the position controller). Body rates are limited by
MC_*RATE_MAX in the controller, as PX4's rate controller limits them.
"""
from __future__ import annotations

import math


def _clip_norm(x: float, y: float, r: float) -> tuple[float, float]:
    n = math.hypot(x, y)
    if n > r:
        return x / n * r, y / n * r
    return x, y


def limit_velocity(v: tuple, lim) -> tuple:
    """NED velocity setpoint [m/s] (NaN = uncontrolled axis) within the speed limits."""
    vx, vy, vz = v
    if not (math.isnan(vx) or math.isnan(vy)):
        vx, vy = _clip_norm(vx, vy, lim.xy_vel_max)
    else:
        r = lim.xy_vel_max
        vx = vx if math.isnan(vx) else max(-r, min(r, vx))
        vy = vy if math.isnan(vy) else max(-r, min(r, vy))
    if not math.isnan(vz):
        vz = max(-lim.v_up_max, min(lim.v_dn_max, vz))
    return vx, vy, vz


def limit_accel(a: tuple, v_ned: tuple, lim) -> tuple:
    """NED acceleration setpoint [m/s^2] within the acceleration limits, and no further
    push along an axis where the vehicle (velocity ``v_ned``) is at its speed limit."""
    ax, ay, az = a
    if not (math.isnan(ax) or math.isnan(ay)):
        ax, ay = _clip_norm(ax, ay, lim.acc_hor_max)
        vx, vy = v_ned[0], v_ned[1]
        vh = math.hypot(vx, vy)
        if vh >= lim.xy_vel_max and ax * vx + ay * vy > 0.0:   # drop the outward part
            k = (ax * vx + ay * vy) / (vh * vh)
            ax, ay = ax - k * vx, ay - k * vy
    else:
        r = lim.acc_hor_max
        ax = ax if math.isnan(ax) else max(-r, min(r, ax))
        ay = ay if math.isnan(ay) else max(-r, min(r, ay))
    if not math.isnan(az):
        az = max(-lim.acc_up, min(lim.acc_dn, az))
        vz = v_ned[2]
        if (vz <= -lim.v_up_max and az < 0.0) or (vz >= lim.v_dn_max and az > 0.0):
            az = 0.0
    return ax, ay, az
