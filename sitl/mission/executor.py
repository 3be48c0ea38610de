"""Mission execution in AUTO.MISSION (PX4 navigator's mission, for the items MAVSDK and
QGC upload to a multicopter): the flight task that flies the stored items, and the one
owner of mission progress.

`MissionTask` is a flight task (sitl/control/flight_task.py): it keeps its own cursor and
legs and reports what happened as events ("mission_started", "item_done", "speed",
"item_reached", "mission_complete"). `MissionProgress` owns the progress everybody else
reads (current item, MAV_MISSION_STATE, the DO_CHANGE_SPEED override) and changes only
through its methods: the commander feeds it the task's events (`apply`) and its own
requests (new mission, jump, pause, speed).
"""
from __future__ import annotations

import math

from sitl.api import Severity
from sitl.control.flight_task import NO_EVENTS, LegTask, TaskContext, TaskEvent
from sitl.control.tasks import GotoTask, LandTask, RtlTask
from sitl.mission.store import (ACTIVE, COMPLETE, DO_CHANGE_SPEED, NAV_LAND, NAV_TAKEOFF,
                          NAV_WAYPOINT, NO_MISSION, NOT_STARTED, PAUSED, item_ned)

NAN = math.nan


class MissionProgress:
    """Mission progress: ``current`` (the item being flown, valid for MISSION_CURRENT),
    ``state`` (MAV_MISSION_STATE) and ``speed_override`` [m/s] (DO_CHANGE_SPEED, from a
    command or a mission item; NaN: MPC_XY_CRUISE)."""

    def __init__(self) -> None:
        self.current = 0
        self.state = NO_MISSION
        self.speed_override = NAN

    @property
    def resume_seq(self) -> int:
        """Where the mission (re)starts: the current item, or 0 once it was complete."""
        return 0 if self.state == COMPLETE else self.current

    def loaded(self, n_items: int) -> None:
        """A new mission of n_items was stored (0: cleared)."""
        self.current = 0
        self.state = NOT_STARTED if n_items else NO_MISSION

    def pause(self) -> None:
        """The vehicle left AUTO.MISSION."""
        if self.state == ACTIVE:
            self.state = PAUSED

    def jump(self, seq: int, restarting: bool) -> None:
        """MISSION_SET_CURRENT to seq; restarting: the mission task starts again at once."""
        self.current = seq
        if not restarting and self.state == COMPLETE:
            self.state = NOT_STARTED

    def set_speed_override(self, speed: float) -> None:
        self.speed_override = speed

    def apply(self, ev: TaskEvent, n_items: int):
        """Take a mission task's event; returns what to report (severity, text, kind, data)
        or None."""
        k = ev.kind
        if k == "mission_started":
            self.current, self.state = ev.seq, ACTIVE
        elif k == "speed":
            self.speed_override = ev.value
        elif k == "item_done":        # PX4 reports DO items reached too (MAVSDK needs it)
            self.current = ev.seq + 1
            return Severity.DEBUG, f"Mission item {ev.seq} done", "mission_item_reached", \
                {"seq": ev.seq}
        elif k == "item_reached":
            self.current = ev.seq + 1
            return Severity.INFO, f"Mission item {ev.seq} reached", "mission_item_reached", \
                {"seq": ev.seq}
        elif k == "mission_complete":
            self.state = COMPLETE
            self.current = max(n_items - 1, 0)   # MISSION_CURRENT stays valid
            return Severity.INFO, "Mission finished, loitering", "mission_complete", {}
        return None


def _f(v: float, default: float) -> float:
    return default if (v is None or not math.isfinite(v)) else v


class MissionTask(LegTask):
    """Flies ctx.mission_items from ctx.mission_seq: a vertical climb first when started on
    the ground, then each item as a leg (Goto, Land, RTL) continuing the last leg's
    trajectory; loiters at the end. Its cursor ``seq`` is its own; progress is reported as
    events."""

    def __init__(self) -> None:
        super().__init__()
        self.seq = 0
        self.hold_t = 0.0
        self.reached = False
        self.kind = "idle"

    @property
    def taking_off(self) -> bool:
        return self.kind in ("climb", "takeoff")

    def activate(self, ctx, prev) -> tuple[TaskEvent, ...]:
        super().activate(ctx, prev)
        self.seq = ctx.mission_seq
        out = [TaskEvent("mission_started", seq=self.seq)]
        if ctx.landed:
            # PX4 climbs vertically first when a mission starts on the ground
            h = ctx.params["MIS_TAKEOFF_ALT"]
            for it in ctx.mission_items[self.seq:]:
                if it.command in (NAV_WAYPOINT, NAV_TAKEOFF):
                    h = max(h, -item_ned(it, ctx.home, ctx.st.pos_ned)[2])
                    break
            x, y, _ = ctx.st.pos_ned
            self._to(ctx, GotoTask(x, y, -h, NAN, v_z=ctx.lim.tko_speed))
            self.kind = "climb"
        else:
            self._start_item(ctx, out)
        return tuple(out)

    def _start_item(self, ctx: TaskContext, out: list) -> TaskContext:
        """Start the item at self.seq (after any DO items); returns the context to fly the
        new leg with (a DO_CHANGE_SPEED takes effect at once)."""
        items = ctx.mission_items
        self.hold_t = 0.0
        self.reached = False
        while self.seq < len(items):
            it = items[self.seq]
            if it.command == DO_CHANGE_SPEED:
                if it.param2 > 0.0:
                    out.append(TaskEvent("speed", value=it.param2))
                    ctx = ctx.with_speed(it.param2)
                out.append(TaskEvent("item_done", seq=self.seq))
                self.seq += 1
                continue
            break
        if self.seq >= len(items):
            self._complete(ctx, out)
            return ctx
        it = items[self.seq]
        here = ctx.st.pos_ned
        if it.command == NAV_WAYPOINT:
            n, e, d = item_ned(it, ctx.home, here)
            yaw = math.radians(it.param4) if math.isfinite(it.param4) else self._yaw_to(ctx, n, e)
            leg, self.kind = GotoTask(n, e, d, yaw), "waypoint"
        elif it.command == NAV_TAKEOFF:
            n, e, d = item_ned(it, ctx.home, here)
            leg = GotoTask(here[0], here[1], min(d, here[2]), NAN, v_z=ctx.lim.tko_speed)
            self.kind = "takeoff"
        elif it.command == NAV_LAND:
            n, e, _ = item_ned(it, ctx.home, here)
            leg, self.kind = GotoTask(n, e, here[2], self._yaw_to(ctx, n, e)), "land_approach"
        else:
            leg, self.kind = RtlTask(), "rtl"
        self._to(ctx, leg)
        return ctx

    @staticmethod
    def _yaw_to(ctx, n, e) -> float:
        x, y, _ = ctx.st.pos_ned
        mode = ctx.params["MIS_YAWMODE"]
        if mode == 1 and math.hypot(n - x, e - y) > 1.0:
            return math.atan2(e - y, n - x)
        if mode in (2, 3) and math.hypot(x, y) > 1.0:
            a = math.atan2(-y, -x)
            return a if mode == 2 else a + math.pi
        return NAN

    def _complete(self, ctx, out: list) -> None:
        out.append(TaskEvent("mission_complete"))
        self.kind = "done"
        last = self.leg
        if isinstance(last, GotoTask):     # loiter at the last waypoint (PX4)
            x, y, z, yaw = last.tx, last.ty, last.tz, last.tyaw
        else:
            (x, y, z), yaw = ctx.st.pos_ned, NAN
        self._to(ctx, GotoTask(x, y, z, yaw) if not ctx.landed else None)

    def _advance(self, ctx, out: list) -> TaskContext:
        out.append(TaskEvent("item_reached", seq=self.seq))
        self.seq += 1
        return self._start_item(ctx, out)

    def on_landed(self, ctx) -> tuple[TaskEvent, ...]:
        out: list = []
        if self.kind in ("land", "rtl"):
            self._advance(ctx, out)
        return tuple(out)

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        L, st, k = ctx.lim, ctx.st, self.kind
        out: list = []
        if k == "climb" and self.leg.reached(st, 1e9, L.alt_rad):
            ctx = self._start_item(ctx, out)
        elif k == "takeoff" and self.leg.reached(st, 1e9, L.alt_rad):
            ctx = self._advance(ctx, out)
        elif k == "waypoint":
            it = ctx.mission_items[self.seq]
            rad = it.param2 if it.param2 > 0.0 else ctx.params["NAV_ACC_RAD"]
            if self.reached or self.leg.reached(st, rad, L.alt_rad):
                self.reached = True
                self.hold_t += ctx.dt
                if self.hold_t >= _f(it.param1, 0.0):
                    ctx = self._advance(ctx, out)
        elif k == "land_approach" and self.leg.reached(st, 1.0, 1e9):
            self._to(ctx, LandTask(self.leg.tx, self.leg.ty))
            self.kind = "land"
        if self.leg is not None:
            out.extend(self.leg.update(ctx))
        return tuple(out) if out else NO_EVENTS
