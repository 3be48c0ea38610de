"""What a mission may contain: one item on its own (`check_item`, as each MISSION_ITEM
arrives) and the whole mission (`check_mission`, before it replaces the stored one), with
PX4's rules (`parse_mavlink_mission_item`, `FeasibilityChecker`) for a multicopter.

Optional parameters may be NaN (MAVSDK sends NaN for "unset"); a required number that is
NaN or infinite is refused, naming the field (`Rejection.field` -> MAV_MISSION_RESULT).
"""
from __future__ import annotations

import math

from sitl.api import FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL, MissionItem
from sitl.mission import items as I

FRAMES_GLOBAL = FRAME_GLOBAL_AMSL + FRAME_GLOBAL_REL
MISSION_TYPE_MISSION = 0        # MAV_MISSION_TYPE_MISSION (fence and rally: issue 11b)


class Rejection(str):
    """Why an item cannot be flown (the text), and which field is at fault (``field``:
    "type", "command", "frame", "x" (lat/lon), "z" (altitude), "param1".."param4" or
    "seq"), so the protocol can pick its result code without reading the text."""
    field: str

    def __new__(cls, text: str, field: str) -> "Rejection":
        r = super().__new__(cls, text)
        r.field = field
        return r


def _opt(v: float, lo: float, hi: float) -> bool:
    """An optional number: NaN, or finite within [lo, hi]."""
    return math.isnan(v) or lo <= v <= hi


def _req(v: float, lo: float, hi: float) -> bool:
    return math.isfinite(v) and lo <= v <= hi


_BIG = 1e9
# Per command: (param index, required?, lo, hi, what) checks of MISSION-frame items.
_PARAMS: dict[int, tuple] = {
    I.DO_JUMP: ((1, True, 0, 65535, "target item"), (2, True, 0, 65535, "repeat count")),
    I.DO_CHANGE_SPEED: ((1, False, 0, 3, "speed type"), (2, True, -2, 1000, "speed")),
    I.NAV_DELAY: ((1, True, -1, 86400, "delay"),),
    I.CONDITION_DELAY: ((1, True, 0, 86400, "delay"),),
    I.CONDITION_DISTANCE: ((1, True, 0, _BIG, "distance"),),
    I.DO_SET_CAM_TRIGG_DIST: ((1, True, 0, 10000, "distance"), (3, False, 0, 1, "trigger")),
    I.DO_SET_CAM_TRIGG_INTERVAL: ((1, True, 0, 3.6e6, "interval"),),
    I.IMAGE_START_CAPTURE: ((2, False, 0, 3600, "interval"), (3, False, 0, 1e6, "count")),
    I.DO_SET_SERVO: ((1, True, 0, 5, "actuator number"),
                     (2, True, -I.PWM_DEFAULT_MAX, I.PWM_DEFAULT_MAX, "PWM value")),
    I.DO_SET_ACTUATOR: tuple((k, False, -1, 1, f"actuator {k}") for k in (1, 2, 3, 4)),
    I.DO_GIMBAL_MANAGER_PITCHYAW: ((1, False, -180, 180, "pitch"), (2, False, -360, 360, "yaw")),
    I.DO_MOUNT_CONTROL: ((1, False, -180, 180, "pitch"), (3, False, -360, 360, "yaw")),
    I.DO_SET_HOME: ((1, False, 0, 1, "use current"),),
}


def check_item(item: MissionItem) -> Rejection | None:
    """None if this emulator (as PX4 on a multicopter) can fly ``item``, else why."""
    if math.isinf(item.z):
        return Rejection("param7 (altitude) is infinite", "z")
    for k, v in ((4, item.param4), (3, item.param3), (2, item.param2), (1, item.param1)):
        if math.isinf(v):
            return Rejection(f"param{k} is infinite", f"param{k}")
    if item.mission_type != MISSION_TYPE_MISSION:
        return Rejection(f"mission type {item.mission_type} not supported here", "type")
    cmd, seq = item.command, item.seq
    name = I.name_of(cmd)
    if cmd in I.VTOL_ONLY:
        return Rejection(f"mission item {seq}: {name} needs a VTOL (this is a multicopter)",
                         "command")
    glob = item.frame in FRAMES_GLOBAL
    if glob and cmd in I.POSITION:
        return _check_position(item, name)
    if cmd in I.NO_POSITION and (item.frame == I.FRAME_MISSION or glob):
        # PX4 parses these in MAV_FRAME_MISSION; a global frame is accepted too (the
        # position ignored), as this emulator always has
        return _check_params(item, name)
    if cmd in I.POSITION or cmd in I.NO_POSITION:
        return Rejection(f"mission item {seq}: {name} in frame {item.frame} not supported "
                         f"(use {'0, 3, 5 or 6' if cmd in I.POSITION else '2'})", "frame")
    return Rejection(f"mission item {seq}: {name} not supported", "command")


def _check_position(item: MissionItem, name: str) -> Rejection | None:
    cmd, seq = item.command, item.seq
    if cmd in (I.NAV_ROI, I.DO_SET_ROI) and item.param1 not in (I.ROI_LOCATION, I.ROI_NONE):
        return Rejection(f"mission item {seq}: {name} mode {item.param1:g} needs frame 2",
                         "param1")
    if not math.isfinite(item.z):
        return Rejection(f"mission item {seq}: {name} altitude is not a number", "z")
    if cmd != I.NAV_LAND and item.x == 0 and item.y == 0 and cmd not in (I.NAV_TAKEOFF,):
        return Rejection(f"mission item {seq}: {name} without a position", "x")
    if not (-90e7 <= item.x <= 90e7 and -180e7 <= item.y <= 180e7):
        return Rejection(f"mission item {seq}: latitude/longitude out of range", "x")
    if cmd == I.NAV_WAYPOINT:
        if not _opt(item.param1, 0, 86400):
            return Rejection(f"mission item {seq}: hold time {item.param1:g} s", "param1")
        if not _opt(item.param2, 0, _BIG):
            return Rejection(f"mission item {seq}: acceptance radius {item.param2:g} m",
                             "param2")
    if cmd == I.NAV_LOITER_TIME and not _req(item.param1, 0, 86400):
        return Rejection(f"mission item {seq}: {name} time {item.param1:g} s", "param1")
    return None


def _check_params(item: MissionItem, name: str) -> Rejection | None:
    p = (0.0, item.param1, item.param2, item.param3, item.param4)
    for k, required, lo, hi, what in _PARAMS.get(item.command, ()):
        if not (_req if required else _opt)(p[k], lo, hi):
            return Rejection(f"mission item {item.seq}: {name} param{k} ({what}) "
                             f"{p[k]:g} out of range [{lo:g}, {hi:g}]", f"param{k}")
    if item.command in (I.NAV_ROI, I.DO_SET_ROI) and \
            item.param1 not in (I.ROI_NONE, I.ROI_WPNEXT, I.ROI_WPINDEX):
        return Rejection(f"mission item {item.seq}: {name} mode {item.param1:g} not supported",
                         "param1")
    if item.command == I.DO_JUMP and item.param1 != int(item.param1):
        return Rejection(f"mission item {item.seq}: DO_JUMP target {item.param1:g} is not an "
                         "item index", "param1")
    return None


def check_mission(items: list[MissionItem], home_alt_amsl: float,
                  acc_rad: float) -> Rejection | None:
    """The whole-mission rules (PX4 FeasibilityChecker for a multicopter, and the DO_JUMP
    targets): None, or why (naming the item). home_alt_amsl [m]; acc_rad: NAV_ACC_RAD [m]."""
    n = len(items)
    found_position = False
    for it in items:
        cmd, seq = it.command, it.seq
        if cmd == I.DO_JUMP:
            t = int(it.param1)
            if t >= n:
                return Rejection(f"mission item {seq}: DO_JUMP to item {t}, which does not "
                                 f"exist ({n} items)", "param1")
            if t == seq:
                return Rejection(f"mission item {seq}: DO_JUMP to itself", "param1")
        if cmd == I.NAV_TAKEOFF:
            alt = it.z if it.frame in FRAME_GLOBAL_REL else it.z - home_alt_amsl
            rad = it.param2 if (math.isfinite(it.param2) and it.param2 > 0.01) else acc_rad
            if alt - 1.0 < rad:
                return Rejection(f"mission item {seq}: takeoff altitude {alt:.1f} m too low "
                                 f"(minimum {rad + 1.0:.1f} m)", "z")
            if found_position:
                return Rejection(f"mission item {seq}: takeoff is not the first waypoint item",
                                 "seq")
        if cmd in I.NAV_POSITION or cmd == I.NAV_RTL:
            found_position = True
    return None
