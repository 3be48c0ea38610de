"""The commander: arming, PX4 flight modes by the table in sitl/commander/modes.py, home, and the
dispatch of each mode to a flight task (sitl/control/tasks.py, sitl/mission/executor.py)
whose setpoint becomes the controller's `sp`. Tasks read a `TaskContext` and return
events, which the commander applies (`_apply`).

One owner per state: arming, mode, home, inputs and the active task here; landed and
auto-disarm in `GroundState` (sitl/commander/landing.py); the stored mission in `MissionStore`
(sitl/mission/store.py); mission progress in `MissionProgress` (sitl/mission/executor.py).

Driven by the MAVLink handlers through the methods below (mission requests in
sitl/commander/missions.py); each request returns a `sitl.api.Result` with a readable
reason (refusals are also emitted as "refused" Events -> STATUSTEXT). `update` runs at the
outer-loop rate from `Vehicle.tick`. No I/O here, no clock is read.
"""
from __future__ import annotations

import math
from typing import Callable

from sitl.commander import modes
from sitl.api import BOOT_MODE, LandedState, Mode, OffboardSetpoint, Result, Severity
from sitl.commander.geo import Geo, GeoRequests
from sitl.commander.missions import MissionRequests
from sitl.control import setpoint as spk
from sitl.control.flight_task import FlightTask, Limits, Sticks, TaskContext, TaskEvent
from sitl.control.setpoint import Setpoint
from sitl.control.tasks import GotoTask
from sitl.control.trajectory import Shaper
from sitl.commander.landing import GroundState
from sitl.mission.store import MissionStore
from sitl.mission.executor import MissionProgress
from sitl.payload import Payload
from sitl.commander.modes import MODE_NAMES, OFFBOARD_FRESH_US, FailsafeView  # noqa: F401 (re-export)


class Commander(MissionRequests, GeoRequests):
    TABLE = modes.TABLE     # mode -> ModeSpec(enter_guard, arm_guard, make_task, on_ground)

    def __init__(self, params, home, m: float, g: float, f_max: float, dt: float,
                 emit: Callable[..., None], failsafe: FailsafeView) -> None:
        """params: ParamStore; home: frames.Home; m [kg], g [m/s^2], f_max [N] per motor;
        dt: outer-loop period [s]; emit(severity, text, kind, **data) publishes Events;
        failsafe: the failsafe monitor's view."""
        self.params, self.home, self.dt, self.emit, self.failsafe = params, home, dt, emit, failsafe
        self.lim = Limits(params, m, g, f_max)
        self.ground = GroundState(params, m * g)
        self.mission = MissionStore()
        self.progress = MissionProgress()
        self.payload = Payload(params, home, emit)     # camera, gimbal, spare outputs
        self.geo = Geo(home)           # fence, rally points, followed target, orbit request
        params.subscribe(self._on_param)
        self.armed = False
        self.mode = BOOT_MODE
        self.landed_state = LandedState.ON_GROUND
        self.sp = Setpoint()           # the controller's setpoint (the active task's, published)
        self.ctx = TaskContext(self.lim, params, home, dt, self.sp)
        self.sticks: Sticks = self.ctx.sticks
        self.offboard = OffboardSetpoint(t_us=-1)
        self.last_setpoint_us: int | None = None
        # Home [m, local NED]: the spawn point until the first arming, then (as PX4) where
        # the vehicle is armed on the ground, or DO_SET_HOME. The local frame never moves.
        self.home_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.t_us, self.state = 0, None       # [us] and VehicleState of the latest update
        self.task: FlightTask | None = None
        self.takeoff_alt: float | None = None     # [m] the last TAKEOFF request (None: param)
        self._mode_after_disarm = Mode.HOLD   # PX4: the last chosen mode that allows arming
        self._traj_stale = True               # the task's traj is not a shaped trajectory

    def _on_param(self, name, value) -> None:
        self.lim.refresh(self.params)
        self.ground.configure()

    landed = property(lambda self: self.ground.landed)     # read-only (GroundState's)

    def sticks_lost(self) -> bool:
        """No live manual control (the failsafe monitor's rule, at the last update's time)."""
        return self.failsafe.manual_lost(self.t_us, self.sticks.t_us)

    def task_context(self) -> TaskContext:
        """The tasks' context, refreshed from the owners' state now."""
        c = self.ctx
        c.st, c.landed, c.home_ned, c.offboard = self.state, self.ground.landed, self.home_ned, \
            self.offboard
        c.speed_override = self.progress.speed_override
        c.mission_items, c.mission_seq = self.mission.items, self.progress.resume_seq
        c.mission_jumps = self.progress.jumps
        c.rally_ned = self.geo.rally.points_ned
        return c

    # --- the outer-loop step ----------------------------------------------------------
    def update(self, st, t_us: int, thrust_cmd: float) -> None:
        """st: VehicleState (NED/FRD); t_us: sim time; thrust_cmd: the controller's last
        collective [N] (for the land detector)."""
        self.t_us, self.state = t_us, st
        self.payload.step(t_us, st, self.home_ned, self.dt)
        sp = self.sp
        if self.task is None:
            self._enter(self.mode)
        if not self.armed:
            sp.kind = spk.OFF
            self.ground.disarmed(st.on_ground)
            self.landed_state = LandedState.ON_GROUND if st.on_ground else LandedState.IN_AIR
            self._reset_traj(st)
            return
        what = self.ground.step(st, thrust_cmd, sp.landing, self.dt)
        if what == "takeoff":
            self.emit(Severity.INFO, "Takeoff detected", "takeoff")
        elif what == "landed":
            self.emit(Severity.INFO, "Landing detected", "landed")
            self._apply(self.task.on_landed(self.task_context()))
        if self.sticks_lost():
            self.sticks.centre()
        sp.landing = False
        landed = self.ground.landed
        task = self.task
        if landed and not self.TABLE[self.mode].on_ground(self):
            sp.kind = spk.IDLE
            self._reset_traj(st)
            events = ()
        else:
            events = task.update(self.task_context())
            sp.copy_from(task.sp)
            if sp.kind != spk.TRAJECTORY or not task.keeps_trajectory:
                self._traj_stale = True
        sp.in_air = not landed
        if events:
            self._apply(events)
        self.landed_state = (LandedState.ON_GROUND if landed else
                             LandedState.TAKEOFF if self.task.taking_off else
                             LandedState.LANDING if sp.landing and self.task.reports_landing
                             else LandedState.IN_AIR)
        why = self.ground.disarm_reason(t_us)
        if why:
            self._disarm(why)

    def _apply(self, events: tuple[TaskEvent, ...]) -> None:
        """Carry out what a task reported: mission progress (its owner reports it), or
        "done": hold at the target."""
        for ev in events:
            if ev.kind == "done":
                self._enter(Mode.HOLD, GotoTask(*ev.target))
                continue
            if ev.kind == "action":
                self.mission_action(self.mission.items[ev.seq])
                continue
            note = self.progress.apply(ev, len(self.mission.items))
            if note is not None:
                sev, text, kind, data = note
                self.emit(sev, text, kind, **data)

    def _reset_traj(self, st) -> None:
        self.task.traj.reset_to(st)
        self._traj_stale = False

    # --- mode switching (the table) ---------------------------------------------------
    def _refuse(self, reason: str, temporary: bool = False) -> Result:
        self.emit(Severity.WARNING, reason, "refused")
        return Result.refuse(reason, temporary)

    def set_mode(self, mode: Mode) -> Result:
        if mode not in self.TABLE:
            return self._refuse(f"Mode {mode.name} not supported")
        if mode == self.mode and self.task is not None:
            return Result.accept()
        why = self.TABLE[mode].enter_guard(self, mode)
        if why:
            return self._refuse(f"Switching to {MODE_NAMES[mode]} denied: {why}",
                                temporary=True)
        self._enter(mode)
        self._intend(mode)
        return Result.accept()

    def _intend(self, mode: Mode) -> None:
        """Remember a chosen mode to return to at disarm unless it prevents arming (PX4's
        UserModeIntention: after landing in Land or Return the mode goes back, e.g. Hold)."""
        if self.TABLE[mode].arm_guard is not modes.not_armable and mode != Mode.TAKEOFF:
            self._mode_after_disarm = mode

    def _enter(self, mode: Mode, task: FlightTask | None = None) -> None:
        st = self.state
        if self.mode == Mode.MISSION and mode != Mode.MISSION:
            self.progress.pause()
        changed = mode != self.mode
        self.mode = mode
        if st is None:
            self.task = None
            return
        prev = self.task.traj if self.task is not None else Shaper()
        if self._traj_stale:      # start from the vehicle, not from a stale trajectory
            prev = Shaper()
            prev.reset_to(st)
            self._traj_stale = False
        self.task = task if task is not None else self.TABLE[mode].make_task(self, prev)
        if self.armed:            # disarmed: activated (afresh) at arming
            self._apply(self.task.activate(self.task_context(), prev))
        if changed:
            self.emit(Severity.INFO, f"Flight mode: {MODE_NAMES[mode]}", "mode", mode=mode.name)

    # --- arming -----------------------------------------------------------------------
    def prearm_check(self) -> str | None:
        """None if arming now would pass the pre-arm checks, else the reason."""
        return modes.prearm_refusal(self)

    @property
    def prearm_ok(self) -> bool:
        """For SYS_STATUS' PREARM_CHECK health bit (MAVSDK's is_armable)."""
        return self.armed or self.prearm_check() is None

    def arm(self, force: bool = False) -> Result:
        if self.armed:
            return Result.accept("already armed")
        st = self.state
        if not force:
            why = self.prearm_check()
            if why:
                return self._refuse(f"Arming denied: {why}")
        self.armed = True
        self.ground.armed(self.t_us, st.on_ground if st is not None else True)
        if st is not None and self.ground.landed:
            self.set_home(st.pos_ned)
        self.emit(Severity.INFO, "Armed" + (" (forced)" if force else ""), "arm")
        if st is not None:
            self._reset_traj(st)
            self._enter(self.mode)
        return Result.accept()

    def set_home(self, ned) -> Result:
        """Home at ned (n, e, d) [m, local NED]: at arming, or MAV_CMD_DO_SET_HOME."""
        n, e, d = (float(x) for x in ned)
        if not all(math.isfinite(x) for x in (n, e, d)):
            return self._refuse("Home not set: position not finite")
        self.home_ned = (n, e, d)
        self.emit(Severity.DEBUG, "Home position set", "home_set", n=n, e=e, d=d)
        return Result.accept()

    def disarm(self, force: bool = False) -> Result:
        if not self.armed:
            return Result.accept("already disarmed")
        if not self.landed and not force:
            return self._refuse("Disarming denied: not landed")
        self._disarm("Disarmed" + (" (forced)" if force else ""))
        return Result.accept()

    def kill(self) -> Result:
        if self.armed:
            self._disarm("Kill: motors stopped", Severity.CRITICAL)
        return Result.accept()

    def _disarm(self, text: str, sev: Severity = Severity.INFO) -> None:
        self.armed = False
        self.sp.kind = spk.OFF
        self.emit(sev, text, "disarm")
        if self.mode != self._mode_after_disarm:
            self._enter(self._mode_after_disarm)

    # --- commands ---------------------------------------------------------------------
    def takeoff(self, alt_rel: float | None = None) -> Result:
        """Climb to alt_rel [m] above home (None/NaN: MIS_TAKEOFF_ALT) in AUTO.TAKEOFF, then
        Hold. Accepted while disarmed (QGC arms after the ACK)."""
        if alt_rel is not None and math.isfinite(alt_rel):
            if not 0.5 <= alt_rel <= 1000.0:
                return self._refuse(f"Takeoff denied: altitude {alt_rel:.1f} m out of range")
            self.takeoff_alt = float(alt_rel)
        else:
            self.takeoff_alt = None
        self._enter(Mode.TAKEOFF)     # afresh, also when already in Takeoff
        return Result.accept()

    def land(self) -> Result:
        return self.set_mode(Mode.LAND)

    def rtl(self) -> Result:
        return self.set_mode(Mode.RTL)

    def hold(self) -> Result:
        return self.set_mode(Mode.HOLD)

    def goto(self, n: float, e: float, d: float, yaw: float | None = None) -> Result:
        """DO_REPOSITION: fly to local NED (n, e, d) [m] at cruise speed and hold there,
        heading yaw [rad] (None/NaN: keep)."""
        if not all(math.isfinite(v) for v in (n, e, d)):
            return self._refuse("Reposition denied: position not finite")
        if not self.armed or self.landed:
            return self._refuse("Reposition denied: vehicle not in the air", temporary=True)
        y = self.task.traj.yaw if yaw is None or not math.isfinite(yaw) else yaw
        self._enter(Mode.HOLD, GotoTask(n, e, d, y))
        self._intend(Mode.HOLD)
        return Result.accept()

    def set_speed(self, speed: float) -> Result:
        """DO_CHANGE_SPEED [m/s]: -1 no change, -2 back to MPC_XY_CRUISE."""
        if speed == -2.0:
            self.progress.set_speed_override(math.nan)
            return Result.accept()
        if speed == -1.0 or math.isnan(speed):
            return Result.accept("no change")
        if not speed > 0.0:
            return self._refuse(f"Speed {speed:.1f} m/s must be > 0")
        # Above MPC_XY_VEL_MAX is accepted and flown at the limit (TaskContext.speed), as PX4.
        self.progress.set_speed_override(float(speed))
        return Result.accept()

    # --- offboard and sticks ----------------------------------------------------------
    def offboard_setpoint(self, sp: OffboardSetpoint) -> None:
        self.offboard = sp
        self.last_setpoint_us = sp.t_us

    def manual_control(self, roll: float, pitch: float, yaw: float, throttle: float) -> None:
        """Sticks in [-1, 1]: roll + right, pitch + forward, yaw + right, throttle -1 min."""
        self.sticks.set(roll, pitch, yaw, throttle, self.t_us)
