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
from sitl.mission import items as I
from sitl.mission.store import ACTIVE, COMPLETE, NO_MISSION, NOT_STARTED, PAUSED, item_ned
from sitl.mission.items import DO_CHANGE_SPEED, NAV_LAND, NAV_TAKEOFF, NAV_WAYPOINT

NAN = math.nan


class MissionProgress:
    """Mission progress: ``current`` (the item being flown, valid for MISSION_CURRENT),
    ``state`` (MAV_MISSION_STATE), ``speed_override`` [m/s] (DO_CHANGE_SPEED, from a
    command or a mission item; NaN: MPC_XY_CRUISE) and ``jumps`` (DO_JUMP item -> jumps
    taken, PX4's do_jump_current_count; reset by a new mission and a start at item 0)."""

    def __init__(self) -> None:
        self.current = 0
        self.state = NO_MISSION
        self.speed_override = NAN
        self.jumps: dict[int, int] = {}

    @property
    def resume_seq(self) -> int:
        """Where the mission (re)starts: the current item, or 0 once it was complete."""
        return 0 if self.state == COMPLETE else self.current

    def loaded(self, n_items: int) -> None:
        """A new mission of n_items was stored (0: cleared)."""
        self.current = 0
        self.state = NOT_STARTED if n_items else NO_MISSION
        self.jumps = {}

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
            if ev.seq == 0:
                self.jumps = {}
        elif k == "jump":
            n = self.jumps.get(ev.seq, 0) + 1
            self.jumps[ev.seq] = n
            self.current = int(ev.value)
            return Severity.DEBUG, f"Mission item {ev.seq}: jump to {int(ev.value)} ({n})", \
                "mission_jump", {"seq": ev.seq, "target": int(ev.value), "count": n}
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


# NAV items whose position is where the vehicle waits (the leg is a Goto there)
_GOTO_KIND = {NAV_WAYPOINT: "waypoint", I.NAV_LOITER_UNLIM: "loiter", I.NAV_LOITER_TIME: "loiter",
              I.NAV_LOITER_TO_ALT: "waypoint"}


class MissionTask(LegTask):
    """Flies ctx.mission_items from ctx.mission_seq: a vertical climb first when started on
    the ground, then each NAV item as a leg (Goto, Land, RTL) continuing the last leg's
    trajectory; the items without a position between them are done at once (DO_JUMP with
    PX4's repeat counts; the others reported as "action" events the commander carries
    out). Loiters at the end. Its cursor ``seq``, its copy of the jump counts and the ROI
    it points the heading at are its own; progress is reported as events."""

    def __init__(self) -> None:
        super().__init__()
        self.seq = 0
        self.hold_t = 0.0
        self.reached = False
        self.kind = "idle"
        self.jumps: dict[int, int] = {}
        self.roi = None        # (n, e, d) [m] the heading points at, or "next" (WPNEXT)

    @property
    def taking_off(self) -> bool:
        return self.kind in ("climb", "takeoff")

    def activate(self, ctx, prev) -> tuple[TaskEvent, ...]:
        super().activate(ctx, prev)
        self.seq = ctx.mission_seq
        self.jumps = {} if self.seq == 0 else dict(ctx.mission_jumps)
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

    def _do_item(self, ctx: TaskContext, it, out: list) -> TaskContext:
        """An item without a position: done now (the cursor moves on, or jumps)."""
        c = it.command
        if c == I.DO_JUMP:
            n = self.jumps.get(self.seq, 0)
            if n < int(it.param2):          # PX4: jump while current count < repeat count
                self.jumps[self.seq] = n + 1
                out.append(TaskEvent("jump", seq=self.seq, value=float(int(it.param1))))
                self.seq = int(it.param1)
                return ctx
        elif c == DO_CHANGE_SPEED:
            if it.param2 > 0.0:
                out.append(TaskEvent("speed", value=it.param2))
                ctx = ctx.with_speed(it.param2)
        else:
            if c in I.ROI_CMDS:
                self.roi = self._roi_of(ctx, it)
            out.append(TaskEvent("action", seq=self.seq))
        out.append(TaskEvent("item_done", seq=self.seq))
        self.seq += 1
        return ctx

    @staticmethod
    def _roi_of(ctx, it):
        if it.command == I.DO_SET_ROI_NONE or (it.command != I.DO_SET_ROI_LOCATION and
                                                it.param1 == I.ROI_NONE):
            return None
        if it.command == I.DO_SET_ROI_WPNEXT_OFFSET or (it.frame == I.FRAME_MISSION and
                                                         it.param1 == I.ROI_WPNEXT):
            return "next"
        if it.frame == I.FRAME_MISSION:
            return None                       # ROI_WPINDEX: not simulated (no heading change)
        return item_ned(it, ctx.home, ctx.st.pos_ned)

    def _start_item(self, ctx: TaskContext, out: list) -> TaskContext:
        """Start the NAV item at or after self.seq (doing the items without a position on
        the way); returns the context to fly the new leg with (a DO_CHANGE_SPEED takes
        effect at once)."""
        items = ctx.mission_items
        self.hold_t = 0.0
        self.reached = False
        guard = 0
        while self.seq < len(items) and items[self.seq].command not in I.NAV_CMDS:
            ctx = self._do_item(ctx, items[self.seq], out)
            guard += 1
            if guard > 100000:                # a jump loop without any NAV item
                self.seq = len(items)
        if self.seq >= len(items):
            self._complete(ctx, out)
            return ctx
        it = items[self.seq]
        here = ctx.st.pos_ned
        c = it.command
        if c in _GOTO_KIND:
            n, e, d = item_ned(it, ctx.home, here)
            yaw = math.radians(it.param4) if (c == NAV_WAYPOINT and math.isfinite(it.param4)) \
                else self._yaw_to(ctx, n, e)
            leg, self.kind = GotoTask(n, e, d, yaw), _GOTO_KIND[c]
        elif c == NAV_TAKEOFF:
            n, e, d = item_ned(it, ctx.home, here)
            leg = GotoTask(here[0], here[1], min(d, here[2]), NAN, v_z=ctx.lim.tko_speed)
            self.kind = "takeoff"
        elif c == NAV_LAND:
            n, e, _ = item_ned(it, ctx.home, here)
            yaw = math.radians(it.param4) if math.isfinite(it.param4) else self._yaw_to(ctx, n, e)
            leg, self.kind = GotoTask(n, e, here[2], yaw), "land_approach"
        elif c == I.NAV_DELAY:
            last = self.leg
            if isinstance(last, GotoTask):    # wait where the last leg ends
                leg = GotoTask(last.tx, last.ty, last.tz, last.tyaw)
            else:
                leg = GotoTask(here[0], here[1], here[2], NAN)
            self.kind = "delay"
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

    def _point_at_roi(self, ctx) -> None:
        """The heading follows the ROI (PX4 multicopters yaw to the region of interest)."""
        leg = self.leg
        if not isinstance(leg, GotoTask):
            return
        if self.roi == "next":
            if not self.kind == "waypoint":
                return
            tn, te = leg.tx, leg.ty
        else:
            tn, te = self.roi[0], self.roi[1]
        x, y, _ = ctx.st.pos_ned
        if math.hypot(tn - x, te - y) > 1.0:
            leg.tyaw = math.atan2(te - y, tn - x)

    def update(self, ctx) -> tuple[TaskEvent, ...]:
        L, st, k = ctx.lim, ctx.st, self.kind
        out: list = []
        if k == "climb" and self.leg.reached(st, 1e9, L.alt_rad):
            ctx = self._start_item(ctx, out)
        elif k == "takeoff" and self.leg.reached(st, 1e9, L.alt_rad):
            ctx = self._advance(ctx, out)
        elif k in ("waypoint", "loiter", "delay"):
            it = ctx.mission_items[self.seq]
            rad = it.param2 if (k == "waypoint" and it.param2 > 0.0) else ctx.params["NAV_ACC_RAD"]
            if k == "delay" or self.reached or self.leg.reached(st, rad, L.alt_rad):
                self.reached = True
                self.hold_t += ctx.dt
                hold = _f(it.param1, 0.0)
                if it.command == I.NAV_LOITER_UNLIM:
                    hold = math.inf            # PX4: never reached; SET_CURRENT moves on
                if self.hold_t >= hold:
                    ctx = self._advance(ctx, out)
        elif k == "land_approach" and self.leg.reached(st, 1.0, 1e9):
            self._to(ctx, LandTask(self.leg.tx, self.leg.ty))
            self.kind = "land"
        if self.roi is not None and self.kind not in ("land", "rtl", "climb", "takeoff"):
            self._point_at_roi(ctx)
        if self.leg is not None:
            out.extend(self.leg.update(ctx))
        return tuple(out) if out else NO_EVENTS
