"""COMMAND_LONG / COMMAND_INT: a table command id -> handler.

Each handler gets the node and a `Cmd` and returns a MAV_RESULT; it may queue messages
to send after the ACK (``cmd.after``). The dispatcher in handlers.py sends exactly one
COMMAND_ACK per command received. Bad numbers raise `Denied` (-> DENIED + STATUSTEXT
naming the field).

Unused params arrive as NaN (MAVSDK) or 0 (pymavlink): both mean "default" where the
field is optional.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from pymavlink.dialects.v20 import common as mav

from sitl.api import (FORCE_ARM_MAGIC, FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL, FRAME_GLOBAL_TERRAIN,
                      Mode, Result)
from sitl.mavlink import failure_cmd
from sitl.sensors.failure_types import (MOTOR as FAILURE_UNIT_MOTOR, OFF as FAILURE_OFF,  # noqa: F401
                                        OK as FAILURE_OK, WRONG as FAILURE_WRONG)

ACCEPTED = mav.MAV_RESULT_ACCEPTED
TEMP_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = mav.MAV_RESULT_DENIED
UNSUPPORTED = mav.MAV_RESULT_UNSUPPORTED
FAILED = mav.MAV_RESULT_FAILED

N_MOTORS = 4
INT32_MAX = (1 << 31) - 1
AMSL_FRAMES = FRAME_GLOBAL_AMSL
REL_FRAMES = FRAME_GLOBAL_REL + FRAME_GLOBAL_TERRAIN  # no terrain model: above home


def _f32(v: float) -> float:
    """A float32 param as its shortest decimal (0.6, not 0.6000000238)."""
    return float(f"{v:.7g}") if isinstance(v, float) else float(v)


class Denied(Exception):
    """A field has a value the command cannot take; str() names the field and why."""


@dataclass
class Cmd:
    command: int
    p: tuple                    # p[1]..p[7]; p[0] unused. COMMAND_INT: p[5], p[6] ints (degE7)
    is_int: bool
    frame: int
    ctx: object                 # handlers.Ctx
    after: list = field(default_factory=list)   # messages to send after the ACK

    def finite(self, i: int, name: str) -> float:
        """A required number."""
        v = self.p[i]
        if not math.isfinite(v):
            raise Denied(f"param{i} ({name}) must be a finite number, got {v}")
        return _f32(v)

    def opt(self, i: int, name: str, zero_is_default: bool = True) -> float | None:
        """An optional number: NaN (and 0 when zero_is_default) -> None; +-Inf denied."""
        v = self.p[i]
        if isinstance(v, float) and math.isnan(v):
            return None
        if not math.isfinite(v):
            raise Denied(f"param{i} ({name}) must be finite or NaN, got {v}")
        if zero_is_default and v == 0:
            return None
        return _f32(v)


def from_result(node, r: Result) -> int:
    """Commander Result -> MAV_RESULT; a refusal is explained by a STATUSTEXT (unless the
    commander already emitted one)."""
    if r.ok:
        return ACCEPTED
    node.explain_refusal(r.reason)
    return TEMP_REJECTED if r.temporary else DENIED


# --- handlers ------------------------------------------------------------------------

def cmd_arm_disarm(node, c: Cmd) -> int:
    p1 = c.finite(1, "arm")
    if p1 not in (0.0, 1.0):
        raise Denied(f"param1 (arm) must be 0 or 1, got {p1:g}")
    p2 = c.p[2]
    force = math.isfinite(p2) and int(p2) == FORCE_ARM_MAGIC
    v = node.vehicle
    return from_result(node, v.arm(force=force) if p1 == 1.0 else v.disarm(force=force))


def cmd_takeoff(node, c: Cmd) -> int:
    alt = c.opt(7, "altitude")
    c.opt(4, "yaw", zero_is_default=False)  # validated only; PX4 keeps the current heading
    rel = None
    if alt is not None:
        home_alt = node.vehicle.home.alt_amsl
        # PX4/QGC send AMSL in p7; MAVProxy sends a relative altitude. Above home: AMSL.
        rel = alt - home_alt if alt > home_alt + 1.0 else alt
        if rel <= 0:
            raise Denied(f"param7 (altitude) {alt:g} m is not above home")
    return from_result(node, node.vehicle.takeoff(rel))


def cmd_land(node, c: Cmd) -> int:
    return from_result(node, node.vehicle.land())


def cmd_rtl(node, c: Cmd) -> int:
    return from_result(node, node.vehicle.rtl())


def cmd_loiter(node, c: Cmd) -> int:
    return from_result(node, node.vehicle.hold())


def cmd_do_set_mode(node, c: Cmd) -> int:
    base = c.finite(1, "base mode")
    main = c.finite(2, "custom main mode")
    sub = c.opt(3, "custom sub mode") or 0.0
    if not int(base) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        raise Denied(f"param1 (base mode) {int(base)} lacks MAV_MODE_FLAG_CUSTOM_MODE_ENABLED")
    mode = Mode.from_main_sub(int(main), int(sub))
    if mode is None:
        raise Denied(f"unknown PX4 mode main {int(main)} sub {int(sub)}")
    # 128 (armed flag) in p1 is never an arm request.
    return from_result(node, node.vehicle.set_mode(mode))


def _target_ned(node, c: Cmd, lat_i: int, lon_i: int, z: float | None):
    """Global target -> local NED; missing coordinates keep the current value."""
    v = node.vehicle
    st = v.state
    if c.is_int:
        has_ll = not (lat_i == 0 and lon_i == 0) and abs(lat_i) <= 900000000 \
            and abs(lon_i) <= 1800000000
        lat, lon = lat_i * 1e-7, lon_i * 1e-7
    else:
        has_ll = all(math.isfinite(x) for x in (c.p[5], c.p[6])) and not (c.p[5] == 0 and c.p[6] == 0)
        lat, lon = float(c.p[5]), float(c.p[6])
        if has_ll and (abs(lat) > 90 or abs(lon) > 180):
            raise Denied(f"param5/6 (lat/lon) {lat:g}/{lon:g} out of range")
    if z is None:
        alt = st.alt_amsl
    elif c.frame in AMSL_FRAMES or not c.is_int:
        alt = z
    elif c.frame in REL_FRAMES:
        alt = v.home.alt_amsl + z
    else:
        raise Denied(f"frame {c.frame} is not supported (use 0/5 AMSL or 3/6 relative)")
    if not has_ll:
        lat, lon = st.lat_deg, st.lon_deg
    return v.home.lla_to_ned(lat, lon, alt)


def cmd_reposition(node, c: Cmd) -> int:
    speed = c.opt(1, "ground speed")
    yaw = c.opt(4, "yaw", zero_is_default=False)
    if c.is_int:
        z = float(c.p[7])
        if math.isinf(z):
            raise Denied(f"z (altitude) must be finite or NaN, got {z}")
        z = None if math.isnan(z) else z
        n, e, d = _target_ned(node, c, int(c.p[5]), int(c.p[6]), z)
    else:
        for i, name in ((5, "latitude"), (6, "longitude"), (7, "altitude")):
            if math.isinf(c.p[i]):
                raise Denied(f"param{i} ({name}) must be finite or NaN, got {c.p[i]}")
        z = None if math.isnan(c.p[7]) else float(c.p[7])
        n, e, d = _target_ned(node, c, 0, 0, z)
    v = node.vehicle
    if speed is not None and speed > 0:
        r = v.set_speed(speed)
        if not r.ok:
            return from_result(node, r)
    return from_result(node, v.goto(n, e, d, yaw))


def cmd_set_home(node, c: Cmd) -> int:
    """DO_SET_HOME: param1 1 = here; else lat/lon (p5/p6 or x/y) and altitude (p7/z)."""
    v = node.vehicle
    if c.opt(1, "use current", zero_is_default=False) == 1.0:
        return from_result(node, v.set_home(v.state.pos_ned))
    if c.is_int:
        lat_i, lon_i, z = int(c.p[5]), int(c.p[6]), float(c.p[7])
        if lat_i == 0 and lon_i == 0 or abs(lat_i) > 900000000 or abs(lon_i) > 1800000000:
            raise Denied(f"x/y (lat/lon) {lat_i}/{lon_i} are not a position")
    else:
        lat, lon, z = (float(c.p[i]) for i in (5, 6, 7))
        if not (math.isfinite(lat) and math.isfinite(lon)) or abs(lat) > 90 or abs(lon) > 180:
            raise Denied(f"param5/6 (lat/lon) {lat:g}/{lon:g} are not a position")
    if not math.isfinite(z):
        raise Denied(f"altitude {z:g} must be finite")
    return from_result(node, v.set_home(_target_ned(node, c, int(c.p[5]),
                                                              int(c.p[6]), z)))


def cmd_change_speed(node, c: Cmd) -> int:
    kind = c.opt(1, "speed type", zero_is_default=False)
    speed = c.finite(2, "speed")
    if kind is not None and kind not in (0.0, 1.0):
        return UNSUPPORTED  # climb/descent speed (types 2, 3) are not simulated
    if speed == -1.0:
        return ACCEPTED  # "no change"
    if speed <= 0:
        raise Denied(f"param2 (speed) must be > 0 m/s, got {speed:g}")
    return from_result(node, node.vehicle.set_speed(speed))


def cmd_mission_start(node, c: Cmd) -> int:
    first = c.opt(1, "first item", zero_is_default=False)
    if first is not None and (first < 0 or first != int(first)):
        raise Denied(f"param1 (first item) must be an index >= 0, got {first:g}")
    return from_result(node, node.vehicle.mission_start(
        None if first is None else int(first)))


def cmd_set_mission_current(node, c: Cmd) -> int:
    seq = c.finite(1, "sequence")
    if seq < 0 or seq != int(seq):
        raise Denied(f"param1 (sequence) must be an index >= 0, got {seq:g}")
    res = from_result(node, node.vehicle.mission_set_current(int(seq)))
    c.after.append(node.streams.build("MISSION_CURRENT"))
    return res


def cmd_pause_continue(node, c: Cmd) -> int:
    p1 = c.finite(1, "continue")
    v = node.vehicle
    if p1 == 0:
        return from_result(node, v.hold())
    if p1 == 1:
        return from_result(node, v.set_mode(Mode.MISSION))
    raise Denied(f"param1 (continue) must be 0 or 1, got {p1:g}")


def cmd_flight_termination(node, c: Cmd) -> int:
    p1 = c.finite(1, "terminate")
    if p1 > 0.5:
        return from_result(node, node.vehicle.kill())
    return ACCEPTED


def _msg_id(c: Cmd) -> int:
    mid = c.finite(1, "message id")
    if mid < 0 or mid != int(mid) or mid > 0xFFFFFF:
        raise Denied(f"param1 (message id) must be an integer id, got {mid:g}")
    return int(mid)


def cmd_request_message(node, c: Cmd) -> int:
    msg = node.streams.build_by_id(_msg_id(c))
    if msg is None:
        return UNSUPPORTED
    c.after.append(msg)
    return ACCEPTED


def cmd_set_message_interval(node, c: Cmd) -> int:
    mid = _msg_id(c)
    interval = c.finite(2, "interval")
    name = node.streams.name_of(mid)
    if name is None:
        return UNSUPPORTED
    if interval < -1:
        raise Denied(f"param2 (interval) must be -1, 0 or > 0 us, got {interval:g}")
    if interval > INT32_MAX:  # MESSAGE_INTERVAL reports it as an int32
        raise Denied(f"param2 (interval) {interval:g} us is over {INT32_MAX} us")
    if name == "HEARTBEAT" and interval == -1:
        raise Denied("param2 (interval): HEARTBEAT cannot be stopped")
    node.streams.set_interval(c.ctx.link, name, interval)
    return ACCEPTED


def cmd_get_message_interval(node, c: Cmd) -> int:
    mid = _msg_id(c)
    name = node.streams.name_of(mid)
    if name is None:
        return UNSUPPORTED
    c.after.append(mav.MAVLink_message_interval_message(
        mid, node.streams.interval_us(c.ctx.link, name)))
    return ACCEPTED


def cmd_autopilot_capabilities(node, c: Cmd) -> int:
    c.after.append(node.streams.build("AUTOPILOT_VERSION"))
    return ACCEPTED


def cmd_get_home(node, c: Cmd) -> int:
    c.after.append(node.streams.build("HOME_POSITION"))
    return ACCEPTED


def cmd_inject_failure(node, c: Cmd) -> int:
    return failure_cmd.inject(node, c, Denied)   # issue 13: sensors and systems too


Handler = Callable[[object, Cmd], int]

from sitl.mavlink.lockstep_cmd import MAV_CMD_SIM_GRANT, cmd_sim_grant  # noqa: E402

TABLE: dict[int, Handler] = {
    mav.MAV_CMD_COMPONENT_ARM_DISARM: cmd_arm_disarm,
    mav.MAV_CMD_NAV_TAKEOFF: cmd_takeoff,
    mav.MAV_CMD_NAV_LAND: cmd_land,
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: cmd_rtl,
    mav.MAV_CMD_NAV_LOITER_UNLIM: cmd_loiter,
    mav.MAV_CMD_DO_SET_MODE: cmd_do_set_mode,
    mav.MAV_CMD_DO_REPOSITION: cmd_reposition,
    mav.MAV_CMD_DO_CHANGE_SPEED: cmd_change_speed,
    mav.MAV_CMD_DO_SET_HOME: cmd_set_home,
    mav.MAV_CMD_MISSION_START: cmd_mission_start,
    mav.MAV_CMD_DO_SET_MISSION_CURRENT: cmd_set_mission_current,
    mav.MAV_CMD_DO_PAUSE_CONTINUE: cmd_pause_continue,
    mav.MAV_CMD_DO_FLIGHTTERMINATION: cmd_flight_termination,
    mav.MAV_CMD_REQUEST_MESSAGE: cmd_request_message,
    mav.MAV_CMD_SET_MESSAGE_INTERVAL: cmd_set_message_interval,
    mav.MAV_CMD_GET_MESSAGE_INTERVAL: cmd_get_message_interval,
    mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: cmd_autopilot_capabilities,
    mav.MAV_CMD_GET_HOME_POSITION: cmd_get_home,
    mav.MAV_CMD_INJECT_FAILURE: cmd_inject_failure,
    MAV_CMD_SIM_GRANT: cmd_sim_grant,   # lockstep (sitl/mavlink/lockstep_cmd.py)
}
