"""MAVLink for Orbit, Follow Me and the geofence (issue 11): MAV_CMD_DO_ORBIT, the
FOLLOW_TARGET input, and the FENCE_STATUS / ORBIT_EXECUTION_STATUS builders. Rows of the
command, handler and stream tables (registered in handlers.py and streams.py); the
fence and rally exchange itself is in mission_proto.py.

DO_ORBIT as PX4 reads it: param1 radius [m] (+ clockwise, - counter-clockwise), param2
tangential speed [m/s], param3 ORBIT_YAW_BEHAVIOUR, x/y (param5/6) the centre, z (param7)
its altitude AMSL, whatever the frame (MAVSDK's Action.do_orbit sends an absolute altitude
in a COMMAND_INT whose frame says relative); NaN (or, in COMMAND_INT, INT32_MAX /
INT32_MIN, which MAVSDK sends for a NaN lat/lon) means "the running orbit's value, or the
default" (the current position and altitude).
"""
from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.commands import Cmd, Denied, from_result

INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1
EST_VEL = 2            # FOLLOW_TARGET est_capabilities bit 1: velocity valid


def _opt(c: Cmd, i: int, name: str) -> float | None:
    v = c.p[i]
    if isinstance(v, float) and math.isnan(v):
        return None
    if not math.isfinite(v):
        raise Denied(f"param{i} ({name}) must be finite or NaN, got {v}")
    return float(v)


def cmd_do_orbit(node, c: Cmd) -> int:
    v = node.vehicle
    radius = _opt(c, 1, "radius")
    speed = _opt(c, 2, "velocity")
    yaw = _opt(c, 3, "yaw behaviour")
    if yaw is not None and (yaw != int(yaw) or not 0 <= yaw <= 5):
        raise Denied(f"param3 (yaw behaviour) must be 0..5, got {yaw:g}")
    if c.is_int:
        xi, yi = int(c.p[5]), int(c.p[6])
        has_ll = xi not in (INT32_MIN, INT32_MAX) and yi not in (INT32_MIN, INT32_MAX)
        lat, lon = xi * 1e-7, yi * 1e-7
    else:
        lat, lon = _opt(c, 5, "latitude"), _opt(c, 6, "longitude")
        has_ll = lat is not None and lon is not None
    if has_ll and (abs(lat) > 90.0 or abs(lon) > 180.0):
        raise Denied(f"param5/6 (lat/lon) {lat:g}/{lon:g} out of range")
    alt = _opt(c, 7, "altitude")
    home = v.home
    centre = None
    if has_ll:
        n, e, _ = home.lla_to_ned(lat, lon, home.alt_amsl)
        centre = (n, e)
    d = None if alt is None else home.alt_amsl - alt
    return from_result(node, v.orbit(radius, speed, None if yaw is None else int(yaw),
                                     centre, d))


COMMANDS = {mav.MAV_CMD_DO_ORBIT: cmd_do_orbit}


def handle_follow_target(node, msg, ctx) -> None:
    """FOLLOW_TARGET (no target fields: any system's tracker is followed, as PX4)."""
    lat, lon, alt = msg.lat * 1e-7, msg.lon * 1e-7, msg.alt
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and math.isfinite(alt)) or \
            (msg.lat == 0 and msg.lon == 0):
        node.count_bad("FOLLOW_TARGET")
        return
    v = node.vehicle
    ned = v.home.lla_to_ned(lat, lon, alt)
    vel = tuple(float(x) for x in msg.vel) if msg.est_capabilities & EST_VEL else None
    v.follow_target(ned, vel, time.monotonic())


HANDLERS = {"FOLLOW_TARGET": handle_follow_target}


# --- streams ---------------------------------------------------------------------------
def fence_status(n):
    breached, count, kind, t_ms, mitigation = n.vehicle.fence_status()
    return mav.MAVLink_fence_status_message(int(breached), min(count, 0xFFFF), kind,
                                            t_ms & 0xFFFFFFFF, mitigation)


def orbiting(n) -> bool:
    return n.vehicle.orbit_status() is not None


def orbit_execution_status(n):
    """The running orbit (radius 0 and no centre when none runs, on request)."""
    v = n.vehicle
    s = v.orbit_status()
    if s is None:
        return mav.MAVLink_orbit_execution_status_message(v.t_us, 0.0, mav.MAV_FRAME_GLOBAL,
                                                          0, 0, 0.0)
    r, cn, ce, d = s
    lat, lon, alt = v.home.ned_to_lla(cn, ce, d)
    return mav.MAVLink_orbit_execution_status_message(
        v.t_us, r, mav.MAV_FRAME_GLOBAL, int(round(lat * 1e7)), int(round(lon * 1e7)), alt)
