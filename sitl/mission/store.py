"""The stored mission: its validation and how an item maps to the local frame (storage
only; executed by sitl/mission/executor.py, carried over MAVLink by
sitl/mavlink/mission_proto.py).

The item set and its rules are PX4's for a multicopter: sitl/mission/items.py (the
commands), sitl/mission/checks.py (one item, and the whole mission: DO_JUMP targets,
takeoff rules). Frames: GLOBAL (0) / GLOBAL_INT (5) with AMSL altitude;
GLOBAL_RELATIVE_ALT (3) / _INT (6) with altitude above home; MISSION (2) for items without
a position. Items are stored verbatim (downloads echo them exactly).
"""
from __future__ import annotations

from sitl.api import FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL, MissionItem
from sitl.mission.checks import MISSION_TYPE_MISSION, Rejection, check_item, check_mission  # noqa: F401
from sitl.mission.items import (DO_CHANGE_SPEED, NAV_CMDS, NAV_LAND, NAV_RTL,  # noqa: F401
                                NAV_TAKEOFF, NAV_WAYPOINT)

# Missions take no terrain frames (PX4 refuses them with MAV_MISSION_UNSUPPORTED_FRAME).
FRAMES_AMSL, FRAMES_REL = FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL
MAX_ITEMS = 1000

# MAV_MISSION_STATE (progress itself is kept by sitl.mission.executor.MissionProgress)
NO_MISSION, NOT_STARTED, ACTIVE, PAUSED, COMPLETE = 1, 2, 3, 4, 5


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

    def replace(self, items: list[MissionItem], home_alt_amsl: float = 0.0,
                acc_rad: float = 2.0) -> str | None:
        """Store ``items`` if every one can be flown and the mission as a whole is feasible
        (else keep the old one whole, return why: a `Rejection` naming the field).
        home_alt_amsl [m]: home's altitude; acc_rad [m]: NAV_ACC_RAD."""
        why = check_count(len(items))
        for it in items if why is None else ():
            why = check_item(it)
            if why:
                break
        if why is None:
            why = check_mission(items, home_alt_amsl, acc_rad)
        if why is None:
            self.items = list(items)
        return why

    def has(self, seq: int) -> bool:
        """Whether item ``seq`` exists."""
        return 0 <= seq < len(self.items)

    def flyable(self) -> bool:
        """A mission with at least one navigation item (else AUTO.MISSION is refused)."""
        return any(it.command in NAV_CMDS for it in self.items)
