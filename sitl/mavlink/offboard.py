"""Offboard setpoint messages -> sitl.api.OffboardSetpoint (local NED / FRD), and
MANUAL_CONTROL -> normalised sticks. Invalid setpoints (NaN/Inf in a used field, unknown
frame, unsupported mask) are dropped: these messages have no ACK.
"""
from __future__ import annotations

import math

from sitl.api import (FRAME_BODY_NED, FRAME_BODY_OFFSET_NED, FRAME_GLOBAL_AMSL as GLOBAL_AMSL,
                      FRAME_GLOBAL_REL as GLOBAL_REL, FRAME_GLOBAL_TERRAIN as GLOBAL_TERRAIN,
                      FRAME_LOCAL_NED, FRAME_LOCAL_OFFSET_NED, OffboardSetpoint)

# POSITION_TARGET_TYPEMASK bits
IGN_PX, IGN_PY, IGN_PZ = 1, 2, 4
IGN_VX, IGN_VY, IGN_VZ = 8, 16, 32
IGN_AX, IGN_AY, IGN_AZ = 64, 128, 256
FORCE_SET = 512
IGN_YAW, IGN_YAW_RATE = 1024, 2048
# ATTITUDE_TARGET_TYPEMASK bits
IGN_ROLL_RATE, IGN_PITCH_RATE, IGN_YAW_RATE_ATT = 1, 2, 4
IGN_THRUST = 64
IGN_ATTITUDE = 128

INT16_MAX = 32767


class Invalid(Exception):
    pass


def _vec(mask: int, bits: tuple[int, int, int], vals, name: str):
    """A 3-vector if any of its axes is used (ignored axes -> NaN), else None."""
    used = [not (mask & b) for b in bits]
    if not any(used):
        return None
    out = []
    for u, v in zip(used, vals):
        if u and not math.isfinite(v):
            raise Invalid(f"{name} is not finite")
        out.append(float(v) if u else math.nan)
    return tuple(out)


def _scalar(mask: int, bit: int, v: float, name: str):
    if mask & bit:
        return None
    if not math.isfinite(v):
        raise Invalid(f"{name} is not finite")
    return float(v)


def _rot_yaw(vec, yaw: float):
    """Body-yaw (heading) frame -> NED, for BODY_NED velocities."""
    if vec is None:
        return None
    c, s = math.cos(yaw), math.sin(yaw)
    x, y, z = vec
    return (c * x - s * y, s * x + c * y, z)


def _add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def local_ned(msg, state, t_us: int) -> OffboardSetpoint:
    mask = msg.type_mask
    if mask & FORCE_SET:
        raise Invalid("force setpoints are not supported")
    pos = _vec(mask, (IGN_PX, IGN_PY, IGN_PZ), (msg.x, msg.y, msg.z), "position")
    vel = _vec(mask, (IGN_VX, IGN_VY, IGN_VZ), (msg.vx, msg.vy, msg.vz), "velocity")
    acc = _vec(mask, (IGN_AX, IGN_AY, IGN_AZ), (msg.afx, msg.afy, msg.afz), "acceleration")
    yaw = _scalar(mask, IGN_YAW, msg.yaw, "yaw")
    yaw_rate = _scalar(mask, IGN_YAW_RATE, msg.yaw_rate, "yaw rate")
    f = msg.coordinate_frame
    heading = state.euler[2]
    if f == FRAME_LOCAL_NED:
        pass
    elif f == FRAME_LOCAL_OFFSET_NED:
        pos = _add(state.pos_ned, pos) if pos is not None else None
    elif f in (FRAME_BODY_NED, FRAME_BODY_OFFSET_NED):
        vel, acc = _rot_yaw(vel, heading), _rot_yaw(acc, heading)
        if pos is not None and f == FRAME_BODY_OFFSET_NED:
            pos = _add(state.pos_ned, _rot_yaw(pos, heading))
    else:
        raise Invalid(f"frame {f} is not supported")
    if pos is None and vel is None and acc is None and yaw is None and yaw_rate is None:
        raise Invalid("every field is ignored")
    return OffboardSetpoint(t_us=t_us, position_ned=pos, velocity_ned=vel, accel_ned=acc,
                            yaw=yaw, yaw_rate=yaw_rate)


def global_int(msg, state, home, t_us: int) -> OffboardSetpoint:
    mask = msg.type_mask
    if mask & FORCE_SET:
        raise Invalid("force setpoints are not supported")
    pos = None
    if (mask & (IGN_PX | IGN_PY | IGN_PZ)) != (IGN_PX | IGN_PY | IGN_PZ):
        if mask & (IGN_PX | IGN_PY | IGN_PZ):
            raise Invalid("partial global positions are not supported")
        if not math.isfinite(msg.alt) or abs(msg.lat_int) > 900000000 \
                or abs(msg.lon_int) > 1800000000:
            raise Invalid("position is not valid")
        f = msg.coordinate_frame
        if f in GLOBAL_AMSL:
            alt = msg.alt
        elif f in GLOBAL_REL or f in GLOBAL_TERRAIN:
            alt = home.alt_amsl + msg.alt
        else:
            raise Invalid(f"frame {f} is not supported")
        pos = home.lla_to_ned(msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt)
    vel = _vec(mask, (IGN_VX, IGN_VY, IGN_VZ), (msg.vx, msg.vy, msg.vz), "velocity")
    acc = _vec(mask, (IGN_AX, IGN_AY, IGN_AZ), (msg.afx, msg.afy, msg.afz), "acceleration")
    yaw = _scalar(mask, IGN_YAW, msg.yaw, "yaw")
    yaw_rate = _scalar(mask, IGN_YAW_RATE, msg.yaw_rate, "yaw rate")
    if pos is None and vel is None and acc is None and yaw is None and yaw_rate is None:
        raise Invalid("every field is ignored")
    return OffboardSetpoint(t_us=t_us, position_ned=pos, velocity_ned=vel, accel_ned=acc,
                            yaw=yaw, yaw_rate=yaw_rate)


def attitude(msg, t_us: int) -> OffboardSetpoint:
    mask = msg.type_mask
    q = None
    if not mask & IGN_ATTITUDE:
        q = tuple(float(v) for v in msg.q)
        if not all(math.isfinite(v) for v in q):
            raise Invalid("attitude quaternion is not finite")
        n = math.sqrt(sum(v * v for v in q))
        if not 0.9 < n < 1.1:
            raise Invalid(f"attitude quaternion norm {n:.3g} is not 1")
        q = tuple(v / n for v in q)
    rates = _vec(mask, (IGN_ROLL_RATE, IGN_PITCH_RATE, IGN_YAW_RATE_ATT),
                 (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate), "body rates")
    thrust = None
    if not mask & IGN_THRUST:
        if not math.isfinite(msg.thrust) or not 0.0 <= msg.thrust <= 1.0:
            raise Invalid("thrust must be in [0, 1]")
        thrust = float(msg.thrust)
    if q is None and rates is None:
        raise Invalid("neither attitude nor rates given")
    return OffboardSetpoint(t_us=t_us, q_frd_ned=q, body_rates_frd=rates, thrust=thrust)


def manual_control(msg) -> tuple[float, float, float, float]:
    """MANUAL_CONTROL -> (roll, pitch, yaw, throttle) in [-1, 1] each.

    x = pitch stick (+ forward), y = roll (+ right), r = yaw (+ right), all [-1000, 1000];
    z = throttle [0, 1000] (QGC/MAVSDK for PX4) -> throttle [-1, 1] (-1 = min).
    INT16_MAX marks an axis as invalid: centred (throttle: middle)."""
    def axis(v: int, lo: int = -1000) -> float | None:
        if v == INT16_MAX:
            return None
        if not lo <= v <= 1000:
            raise Invalid(f"axis value {v} outside [{lo}, 1000]")
        return v / 1000.0
    pitch = axis(msg.x) or 0.0
    roll = axis(msg.y) or 0.0
    yaw = axis(msg.r) or 0.0
    z = axis(msg.z)
    throttle = 0.0 if z is None else max(0.0, z) * 2.0 - 1.0
    return roll, pitch, yaw, throttle
