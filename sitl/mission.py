"""The stored mission and its execution in AUTO.MISSION (PX4 navigator's mission, for the
items MAVSDK and QGC upload to a multicopter).

Supported: NAV_WAYPOINT (16: p1 hold [s], p2 acceptance radius [m], p4 yaw [deg]),
NAV_TAKEOFF (22), NAV_LAND (21), NAV_RETURN_TO_LAUNCH (20), DO_CHANGE_SPEED (178, p2 [m/s]).
Frames: GLOBAL (0) / GLOBAL_INT (5) with AMSL altitude; GLOBAL_RELATIVE_ALT (3) /
_INT (6) with altitude above home; x/y lat/lon in degE7. Items are stored verbatim.
"""
from __future__ import annotations

import math

from sitl.api import FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL, MissionItem, Severity
from sitl.control.tasks import GotoTask, LandTask, RtlTask

NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED = 16, 20, 21, 22, 178
NAV_CMDS = (NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF)
SUPPORTED = {NAV_WAYPOINT: "NAV_WAYPOINT", NAV_RTL: "NAV_RETURN_TO_LAUNCH",
             NAV_LAND: "NAV_LAND", NAV_TAKEOFF: "NAV_TAKEOFF", DO_CHANGE_SPEED: "DO_CHANGE_SPEED"}
# Missions take no terrain frames (PX4 refuses them with MAV_MISSION_UNSUPPORTED_FRAME).
FRAMES_AMSL, FRAMES_REL = FRAME_GLOBAL_AMSL, FRAME_GLOBAL_REL

NO_MISSION, NOT_STARTED, ACTIVE, PAUSED, COMPLETE = 1, 2, 3, 4, 5


def check_item(item: MissionItem) -> str | None:
    """None if this emulator can fly ``item``, else the reason."""
    if item.mission_type != 0:
        return f"mission type {item.mission_type} not supported (only plain missions)"
    if item.command not in SUPPORTED:
        return f"mission item {item.seq}: command {item.command} not supported"
    if item.command in (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND) and \
            item.frame not in FRAMES_AMSL + FRAMES_REL:
        return f"mission item {item.seq}: frame {item.frame} not supported (use 0, 3, 5 or 6)"
    for v in (item.z,) if item.command in (NAV_WAYPOINT, NAV_TAKEOFF) else ():
        if not math.isfinite(v):
            return f"mission item {item.seq}: altitude is not a number"
    if item.command == NAV_WAYPOINT and (item.x == 0 and item.y == 0):
        return f"mission item {item.seq}: waypoint without a position"
    if item.command in (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND) and \
            not (-90e7 <= item.x <= 90e7 and -180e7 <= item.y <= 180e7):
        return f"mission item {item.seq}: latitude/longitude out of range"
    return None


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


def _f(v: float, default: float) -> float:
    return default if (v is None or not math.isfinite(v)) else v


class MissionTask:
    """Runs the stored mission from ``c.mission_current`` (a commander task)."""

    def __init__(self) -> None:
        self.leg = None
        self.hold_t = 0.0
        self.reached = False
        self.kind = "idle"

    def enter(self, c, st) -> None:
        if c.mission_state == COMPLETE:
            c.mission_current = 0
        c.mission_state = ACTIVE
        self.leg = None
        if c.landed:
            # PX4 climbs vertically first when a mission starts on the ground
            h = c.params["MIS_TAKEOFF_ALT"]
            for it in c.mission_items[c.mission_current:]:
                if it.command in (NAV_WAYPOINT, NAV_TAKEOFF):
                    h = max(h, -item_ned(it, c.home, st.pos_ned)[2])
                    break
            x, y, _ = st.pos_ned
            self.leg = GotoTask(x, y, -h, math.nan, v_z=c.lim.tko_speed)
            self.leg.enter(c, st)
            self.kind = "climb"
        else:
            self._start_item(c, st)

    @property
    def taking_off(self) -> bool:
        return self.kind in ("climb", "takeoff")

    def _start_item(self, c, st) -> None:
        items = c.mission_items
        self.hold_t = 0.0
        self.reached = False
        while c.mission_current < len(items):
            it = items[c.mission_current]
            if it.command == DO_CHANGE_SPEED:
                if it.param2 > 0.0:
                    c.lim.speed_override = it.param2
                # PX4 reports DO items reached too (MAVSDK's is_mission_finished needs it)
                c.emit(Severity.DEBUG, f"Mission item {c.mission_current} done",
                       "mission_item_reached", seq=c.mission_current)
                c.mission_current += 1
                continue
            break
        if c.mission_current >= len(items):
            self._complete(c, st)
            return
        it = items[c.mission_current]
        here = st.pos_ned
        if it.command == NAV_WAYPOINT:
            n, e, d = item_ned(it, c.home, here)
            yaw = math.radians(it.param4) if math.isfinite(it.param4) else self._yaw_to(c, st, n, e)
            self.leg = GotoTask(n, e, d, yaw)
            self.kind = "waypoint"
        elif it.command == NAV_TAKEOFF:
            n, e, d = item_ned(it, c.home, here)
            self.leg = GotoTask(here[0], here[1], min(d, here[2]), math.nan, v_z=c.lim.tko_speed)
            self.kind = "takeoff"
        elif it.command == NAV_LAND:
            n, e, _ = item_ned(it, c.home, here)
            self.leg = GotoTask(n, e, here[2], self._yaw_to(c, st, n, e))
            self.kind = "land_approach"
        else:
            self.leg = RtlTask()
            self.kind = "rtl"
        self.leg.enter(c, st)

    def _yaw_to(self, c, st, n, e) -> float:
        x, y, _ = st.pos_ned
        mode = c.params["MIS_YAWMODE"]
        if mode == 1 and math.hypot(n - x, e - y) > 1.0:
            return math.atan2(e - y, n - x)
        if mode in (2, 3) and math.hypot(x, y) > 1.0:
            a = math.atan2(-y, -x)
            return a if mode == 2 else a + math.pi
        return math.nan

    def _complete(self, c, st) -> None:
        c.mission_state = COMPLETE
        c.mission_current = max(len(c.mission_items) - 1, 0)   # MISSION_CURRENT stays valid
        self.kind = "done"
        c.emit(Severity.INFO, "Mission finished, loitering", "mission_complete")
        last = self.leg
        if isinstance(last, GotoTask):     # loiter at the last waypoint (PX4)
            x, y, z, yaw = last.tx, last.ty, last.tz, last.tyaw
        else:
            (x, y, z), yaw = st.pos_ned, math.nan
        self.leg = GotoTask(x, y, z, yaw) if not c.landed else None
        if self.leg is not None:
            self.leg.enter(c, st)

    def _advance(self, c, st) -> None:
        c.emit(Severity.INFO, f"Mission item {c.mission_current} reached",
               "mission_item_reached", seq=c.mission_current)
        c.mission_current += 1
        self._start_item(c, st)

    def landed(self, c, st) -> None:
        """The commander's land detector fired while this task ran."""
        if self.kind in ("land", "rtl"):
            self._advance(c, st)

    def update(self, c, st, dt) -> None:
        L = c.lim
        k = self.kind
        if k == "climb" and self.leg.reached(st, 1e9, L.alt_rad):
            self._start_item(c, st)
        elif k == "takeoff" and self.leg.reached(st, 1e9, L.alt_rad):
            self._advance(c, st)
        elif k == "waypoint":
            it = c.mission_items[c.mission_current]
            rad = it.param2 if it.param2 > 0.0 else c.params["NAV_ACC_RAD"]
            if self.reached or self.leg.reached(st, rad, L.alt_rad):
                self.reached = True
                self.hold_t += dt
                if self.hold_t >= _f(it.param1, 0.0):
                    self._advance(c, st)
        elif k == "land_approach" and self.leg.reached(st, 1.0, 1e9):
            self.leg = LandTask(self.leg.tx, self.leg.ty)
            self.leg.enter(c, st)
            self.kind = "land"
        if self.leg is not None:
            self.leg.update(c, st, dt)

    @property
    def landing(self) -> bool:
        return self.kind == "land" or (self.kind == "rtl" and self.leg.phase == "land")
