"""The stored mission: what it may contain and how an item maps to the local frame
(storage and validation only; executed by sitl/mission/executor.py, carried over MAVLink
by sitl/mavlink/mission_proto.py).

Supported: NAV_WAYPOINT (16: p1 hold [s], p2 acceptance radius [m], p4 yaw [deg]),
NAV_TAKEOFF (22), NAV_LAND (21), NAV_RETURN_TO_LAUNCH (20), DO_CHANGE_SPEED (178, p2 [m/s]).
Frames: GLOBAL (0) / GLOBAL_INT (5) with AMSL altitude; GLOBAL_RELATIVE_ALT (3) /
_INT (6) with altitude above home; x/y lat/lon in degE7. Items are stored verbatim.
"""
from __future__ import annotations

import math

from sitl.api import FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL, MissionItem

NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED = 16, 20, 21, 22, 178
NAV_CMDS = (NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF)
SUPPORTED = {NAV_WAYPOINT: "NAV_WAYPOINT", NAV_RTL: "NAV_RETURN_TO_LAUNCH",
             NAV_LAND: "NAV_LAND", NAV_TAKEOFF: "NAV_TAKEOFF", DO_CHANGE_SPEED: "DO_CHANGE_SPEED"}
# Missions take no terrain frames (PX4 refuses them with MAV_MISSION_UNSUPPORTED_FRAME).
FRAMES_AMSL, FRAMES_REL = FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL
MAX_ITEMS = 1000
MISSION_TYPE_MISSION = 0        # MAV_MISSION_TYPE: plain missions only (no fence, no rally)

# MAV_MISSION_STATE (progress itself is kept by sitl.mission.executor.MissionProgress)
NO_MISSION, NOT_STARTED, ACTIVE, PAUSED, COMPLETE = 1, 2, 3, 4, 5


class Rejection(str):
    """Why an item cannot be flown (the text), and which field is at fault (``field``:
    "type", "command", "frame", "x" (lat/lon), "z" (altitude) or "param1".."param4"),
    so the protocol can pick its result code without reading the text."""
    field: str

    def __new__(cls, text: str, field: str) -> "Rejection":
        r = super().__new__(cls, text)
        r.field = field
        return r


def check_item(item: MissionItem) -> Rejection | None:
    """None if this emulator can fly ``item``, else the reason."""
    if math.isinf(item.z):
        return Rejection("param7 (altitude) is infinite", "z")
    for k, v in ((4, item.param4), (3, item.param3), (2, item.param2), (1, item.param1)):
        if math.isinf(v):
            return Rejection(f"param{k} is infinite", f"param{k}")
    if item.mission_type != MISSION_TYPE_MISSION:
        return Rejection(f"mission type {item.mission_type} not supported (only plain missions)",
                         "type")
    if item.command not in SUPPORTED:
        return Rejection(f"mission item {item.seq}: command {item.command} not supported",
                         "command")
    if item.command in (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND) and \
            item.frame not in FRAMES_AMSL + FRAMES_REL:
        return Rejection(f"mission item {item.seq}: frame {item.frame} not supported "
                         "(use 0, 3, 5 or 6)", "frame")
    if item.command in (NAV_WAYPOINT, NAV_TAKEOFF) and not math.isfinite(item.z):
        return Rejection(f"mission item {item.seq}: altitude is not a number", "z")
    if item.command == NAV_WAYPOINT and (item.x == 0 and item.y == 0):
        return Rejection(f"mission item {item.seq}: waypoint without a position", "x")
    if item.command in (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND) and \
            not (-90e7 <= item.x <= 90e7 and -180e7 <= item.y <= 180e7):
        return Rejection(f"mission item {item.seq}: latitude/longitude out of range", "x")
    return None


def check_count(n: int) -> str | None:
    """None if a mission of n items fits, else the reason."""
    return f"{n} items (max {MAX_ITEMS})" if n > MAX_ITEMS else None


def item_ned(item: MissionItem, home, here):
    """Target of a NAV item in local NED [m]; lat/lon 0/0 means "here" (here = (n, e, d))."""
    if item.x == 0 and item.y == 0:
        n, e = here[0], here[1]
        lat, lon = None, None
    else:
        lat, lon = item.x * 1e-7, item.y * 1e-7
    if item.frame in FRAMES_REL:
        d = -item.z
        if lat is not None:
            n, e, _ = home.lla_to_ned(lat, lon, home.alt_amsl)
    else:
        if lat is None:
            d = home.alt_amsl - item.z
        else:
            n, e, d = home.lla_to_ned(lat, lon, item.z)
    return n, e, d


class MissionStore:
    """The one stored mission (items verbatim, each one checked)."""

    def __init__(self) -> None:
        self.items: list[MissionItem] = []

    def replace(self, items: list[MissionItem]) -> str | None:
        """Store ``items`` if every one can be flown (else keep the old, return why)."""
        why = check_count(len(items))
        for it in items if why is None else ():
            why = check_item(it)
            if why:
                break
        if why is None:
            self.items = list(items)
        return why

    def has(self, seq: int) -> bool:
        """Whether item ``seq`` exists."""
        return 0 <= seq < len(self.items)

    def flyable(self) -> bool:
        """A mission with at least one navigation item (else AUTO.MISSION is refused)."""
        return any(it.command in NAV_CMDS for it in self.items)
