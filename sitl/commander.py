"""The commander: arming and PX4 flight modes as a transition table, land detection and
auto-disarm, and the dispatch of each mode to a flight task (sitl/control/tasks.py,
sitl/mission.py) that writes the controller's `Setpoint`.

Driven by the MAVLink handlers through the explicit methods below; every request returns
a `sitl.api.Result` whose reason is human-readable (refusals are also emitted as
"refused" Events, which become STATUSTEXT). `update` runs at the outer-loop rate from
`Vehicle.tick`. No I/O here.
"""
from __future__ import annotations

import math
from typing import Callable

from sitl import mission as ms
from sitl.api import LandedState, MissionItem, Mode, OffboardSetpoint, Result, Severity
from sitl.control import setpoint as spk
from sitl.control.attitude import yaw_of
from sitl.control.land_detector import LandDetector
from sitl.control.setpoint import Setpoint
from sitl.control.tasks import (GotoTask, LandTask, Limits, ManualTask, OffboardTask, RtlTask,
                                Sticks, stopping_point)
from sitl.control.trajectory import Shaper

MODE_NAMES = {Mode.MANUAL: "Manual", Mode.ALTCTL: "Altitude", Mode.POSCTL: "Position",
              Mode.STABILIZED: "Stabilized", Mode.TAKEOFF: "Takeoff", Mode.HOLD: "Hold",
              Mode.MISSION: "Mission", Mode.RTL: "Return", Mode.LAND: "Land",
              Mode.OFFBOARD: "Offboard"}
OFFBOARD_FRESH_US = 500_000     # a setpoint stream (> 2 Hz) must be running to enter OFFBOARD
MAX_ARM_TILT = math.radians(30.0)
MAX_ARM_RATE = 0.5              # [rad/s]
LIFTOFF_HEIGHT = 0.3            # [m] above the ground: in the air
from sitl.api import FORCE_ARM_MAGIC as FORCE  # noqa: E402 (forced arm/disarm; one copy)


class Commander:
    # mode -> (guard to enter it, guard to arm in it, task factory); guards return a reason
    TABLE: dict[Mode, tuple[str | None, str | None, str]] = {
        Mode.MANUAL: ("_g_sticks", "_g_throttle_low", "_t_stab"),
        Mode.STABILIZED: ("_g_sticks", "_g_throttle_low", "_t_stab"),
        Mode.ALTCTL: ("_g_sticks", "_g_sticks", "_t_alt"),
        Mode.POSCTL: ("_g_sticks", "_g_sticks", "_t_pos"),
        Mode.HOLD: (None, None, "_t_hold"),
        Mode.TAKEOFF: (None, None, "_t_takeoff"),
        Mode.MISSION: ("_g_mission", "_g_mission", "_t_mission"),
        Mode.RTL: (None, "_g_not_armable", "_t_rtl"),
        Mode.LAND: (None, "_g_not_armable", "_t_land"),
        Mode.OFFBOARD: ("_g_offboard", "_g_offboard", "_t_offboard"),
    }

    def __init__(self, params, home, m: float, g: float, f_max: float, dt: float,
                 emit: Callable[..., None]) -> None:
        """params: ParamStore; home: frames.Home; m [kg], g [m/s^2], f_max [N] per motor;
        dt: outer-loop period [s]; emit(severity, text, kind, **data) publishes Events."""
        self.params, self.home, self.dt, self.emit = params, home, dt, emit
        self.lim = Limits(params, m, g, f_max)
        self.detector = LandDetector(m * g)
        self.detector.configure(params)
        params.subscribe(self._on_param)
        self.armed = False
        self.mode = Mode.HOLD
        self.landed_state = LandedState.ON_GROUND
        self.landed = True
        self.sp = Setpoint()
        self.shaper = Shaper()
        self.sticks = Sticks()
        self.offboard = OffboardSetpoint(t_us=-1)
        self.last_setpoint_us: int | None = None
        # The failsafe monitor's view, plugged in by the vehicle (no clock is read here):
        # streams live in wall time (clients send at wall rates, sparse in sim time at
        # --speed 20), and manual-control loss (its action is the monitor's; we centre).
        self.setpoints_wall_alive: Callable[[], bool] = lambda: False
        self.sticks_lost: Callable[[], bool] = lambda: False
        # Home [m, local NED]: the spawn point until the first arming, then (as PX4) where
        # the vehicle is armed on the ground, or DO_SET_HOME. The local frame never moves.
        self.home_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.mission_items: list[MissionItem] = []
        self.mission_current = 0
        self.mission_state = ms.NO_MISSION
        self.t_us = 0
        self.state = None
        self.task = None
        self._mode_after_disarm = Mode.HOLD   # PX4: the last chosen mode that allows arming
        self._takeoff_alt: float | None = None
        self._t_armed = 0
        self._landed_t = 0.0
        self._took_off = False
        self._shaper_stale = True

    def _on_param(self, name, value) -> None:
        self.lim.refresh(self.params)
        self.detector.configure(self.params)

    # --- the outer-loop step ----------------------------------------------------------
    def update(self, st, t_us: int, thrust_cmd: float) -> None:
        """st: VehicleState (NED/FRD); t_us: sim time; thrust_cmd: the controller's last
        collective [N] (for the land detector)."""
        self.t_us, self.state = t_us, st
        sp, dt = self.sp, self.dt
        if self.task is None:
            self._enter(self.mode)
        if not self.armed:
            sp.kind = spk.OFF
            self.landed = st.on_ground
            self.landed_state = LandedState.ON_GROUND if st.on_ground else LandedState.IN_AIR
            self._reset_shaper(st)
            return
        if self.landed:
            if -st.pos_ned[2] > LIFTOFF_HEIGHT and not st.on_ground:
                self.landed = False
                self._took_off = True
                self.detector.reset(False)
                self.emit(Severity.INFO, "Takeoff detected", "takeoff")
        elif self.detector.update(st.v_ned, thrust_cmd, sp.landing, dt):
            self._on_landed(st)
        if self.sticks_lost():   # stale sticks never keep steering: centred
            k = self.sticks
            k.roll = k.pitch = k.yaw = k.throttle = 0.0
        sp.landing = False
        self._landed_t = self._landed_t + dt if self.landed else 0.0
        if self.landed and not self._runs_on_ground():
            sp.kind = spk.IDLE
            self._reset_shaper(st)
        else:
            self.task.update(self, st, dt)
            if sp.kind != spk.TRAJECTORY or isinstance(self.task, OffboardTask):
                self._shaper_stale = True
        sp.in_air = not self.landed
        if self.mode == Mode.TAKEOFF and not self.landed and \
                abs(self.shaper.z - self.task.tz) < 1e-3 and \
                self.task.reached(st, 1e9, self.lim.alt_rad):
            t = self.task
            self._enter(Mode.HOLD, GotoTask(t.tx, t.ty, t.tz, t.tyaw))
        self.landed_state = (LandedState.ON_GROUND if self.landed else
                             LandedState.TAKEOFF if self._taking_off() else
                             LandedState.LANDING if sp.landing else LandedState.IN_AIR)
        self._auto_disarm(t_us)

    def _on_landed(self, st) -> None:
        self.landed = True
        self.detector.reset(True)
        self.emit(Severity.INFO, "Landing detected", "landed")
        if self.mode == Mode.MISSION:
            self.task.landed(self, st)

    def _runs_on_ground(self) -> bool:
        """Whether the current task flies from the ground (else: motors at idle)."""
        m = self.mode
        if m == Mode.TAKEOFF or m in (Mode.OFFBOARD, Mode.STABILIZED, Mode.MANUAL):
            return True
        if m in (Mode.POSCTL, Mode.ALTCTL):
            return self.sticks.throttle > 0.3
        if m == Mode.MISSION:
            return self.task.taking_off
        return False

    def _taking_off(self) -> bool:
        return self.mode == Mode.TAKEOFF or (self.mode == Mode.MISSION and self.task.taking_off)

    def _auto_disarm(self, t_us: int) -> None:
        if not self.landed:
            return
        p = self.params
        if self._took_off:
            lim = p["COM_DISARM_LAND"]
            if lim >= 0.0 and self._landed_t >= lim:
                self._disarm("Disarmed after landing")
        else:
            lim = p["COM_DISARM_PRFLT"]
            if lim > 0.0 and t_us - self._t_armed >= lim * 1e6:
                self._disarm("Disarmed: no takeoff within COM_DISARM_PRFLT")

    def _reset_shaper(self, st) -> None:
        x, y, z = st.pos_ned
        self.shaper.reset(x, y, z, yaw=yaw_of(*st.q_frd_ned))
        self._shaper_stale = False

    # --- mode switching (the table) ---------------------------------------------------
    def _refuse(self, reason: str, temporary: bool = False) -> Result:
        self.emit(Severity.WARNING, reason, "refused")
        return Result.refuse(reason, temporary)

    def _guard(self, name: str | None, mode: Mode) -> str | None:
        return getattr(self, name)(mode) if name else None

    def set_mode(self, mode: Mode) -> Result:
        if mode not in self.TABLE:
            return self._refuse(f"Mode {mode.name} not supported")
        if mode == self.mode and self.task is not None:
            return Result.accept()
        why = self._guard(self.TABLE[mode][0], mode)
        if why:
            return self._refuse(f"Switching to {MODE_NAMES[mode]} denied: {why}",
                                temporary=True)
        self._enter(mode)
        self._intend(mode)
        return Result.accept()

    def _intend(self, mode: Mode) -> None:
        """Remember a chosen mode to return to at disarm unless it prevents arming (PX4's
        UserModeIntention: after landing in Land or Return the mode goes back, e.g. Hold)."""
        if self.TABLE[mode][1] != "_g_not_armable" and mode != Mode.TAKEOFF:
            self._mode_after_disarm = mode

    def _enter(self, mode: Mode, task=None) -> None:
        st = self.state
        if self.mode == Mode.MISSION and mode != Mode.MISSION and self.mission_state == ms.ACTIVE:
            self.mission_state = ms.PAUSED
        changed = mode != self.mode
        self.mode = mode
        if st is None:
            self.task = None
            return
        if self._shaper_stale:
            self._reset_shaper(st)
        self.task = task if task is not None else getattr(self, self.TABLE[mode][2])(st)
        if self.armed:            # disarmed: entered (afresh) at arming
            self.task.enter(self, st)
        if changed:
            self.emit(Severity.INFO, f"Flight mode: {MODE_NAMES[mode]}", "mode", mode=mode.name)

    # guards
    def _g_sticks(self, mode) -> str | None:
        # the same rule as the loss failsafe (COM_RC_LOSS_T, or live in wall time)
        return "no manual control input" if self.sticks_lost() else None

    def _g_throttle_low(self, mode) -> str | None:
        return self._g_sticks(mode) or (None if self.sticks.throttle < -0.8 or not self.landed
                                        else "throttle not at minimum")

    def _g_mission(self, mode) -> str | None:
        if not any(it.command in ms.NAV_CMDS for it in self.mission_items):
            return "no valid mission"
        return None

    def _g_not_armable(self, mode) -> str | None:
        return f"{MODE_NAMES[mode]} mode is not armable"

    def _g_offboard(self, mode) -> str | None:
        t = self.last_setpoint_us
        ok = t is not None and (self.t_us - t <= OFFBOARD_FRESH_US or self.setpoints_wall_alive())
        return None if ok else "no offboard setpoint stream"

    # task factories
    def _t_hold(self, st):
        x, y, z = stopping_point(self, st)
        return GotoTask(x, y, z, self.shaper.yaw)

    def _t_takeoff(self, st):
        alt = self._takeoff_alt if self._takeoff_alt is not None else self.params["MIS_TAKEOFF_ALT"]
        x, y, _ = st.pos_ned
        return GotoTask(x, y, -alt, self.shaper.yaw, v_z=self.lim.tko_speed)

    def _t_land(self, st):
        return LandTask()

    def _t_rtl(self, st):
        return RtlTask()

    def _t_mission(self, st):
        return ms.MissionTask()

    def _t_offboard(self, st):
        return OffboardTask()

    def _t_stab(self, st):
        return ManualTask("stab")

    def _t_alt(self, st):
        return ManualTask("alt")

    def _t_pos(self, st):
        return ManualTask("pos")

    # --- arming -----------------------------------------------------------------------

    def prearm_check(self) -> str | None:
        """None if arming now would pass the pre-arm checks, else the reason."""
        why = self._guard(self.TABLE[self.mode][1], self.mode)
        if why:
            return why
        st = self.state
        if st is not None:
            roll, pitch, _ = st.euler
            if max(abs(roll), abs(pitch)) > MAX_ARM_TILT:
                return "vehicle not level"
            if math.sqrt(sum(w * w for w in st.omega_frd)) > MAX_ARM_RATE:
                return "vehicle is moving"
        return None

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
        self._t_armed = self.t_us
        self._took_off = False
        self._landed_t = 0.0
        self.landed = st.on_ground if st is not None else True
        self.detector.reset(self.landed)
        if st is not None and self.landed:
            self.set_home(st.pos_ned)
        self.emit(Severity.INFO, "Armed" + (" (forced)" if force else ""), "arm")
        if st is not None:
            self._reset_shaper(st)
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
            self._takeoff_alt = float(alt_rel)
        else:
            self._takeoff_alt = None
        self.task = None if self.mode == Mode.TAKEOFF else self.task
        self._enter(Mode.TAKEOFF)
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
        y = self.shaper.yaw if yaw is None or not math.isfinite(yaw) else yaw
        self._enter(Mode.HOLD, GotoTask(n, e, d, y))
        self._intend(Mode.HOLD)
        return Result.accept()

    def set_speed(self, speed: float) -> Result:
        """DO_CHANGE_SPEED [m/s]: -1 no change, -2 back to MPC_XY_CRUISE."""
        if speed == -2.0:
            self.lim.speed_override = math.nan
            return Result.accept()
        if speed == -1.0 or math.isnan(speed):
            return Result.accept("no change")
        if not speed > 0.0:
            return self._refuse(f"Speed {speed:.1f} m/s must be > 0")
        # Above MPC_XY_VEL_MAX is accepted and flown at the limit (Limits.speed), as PX4.
        self.lim.speed_override = float(speed)
        return Result.accept()

    # --- missions ---------------------------------------------------------------------
    def mission_check(self, item: MissionItem) -> str | None:
        return ms.check_item(item)

    def mission_set(self, items: list[MissionItem]) -> Result:
        for it in items:
            why = ms.check_item(it)
            if why:
                return self._refuse(f"Mission rejected: {why}")
        self.mission_items = list(items)
        self.mission_current = 0
        self.mission_state = ms.NOT_STARTED if items else ms.NO_MISSION
        if self.mode == Mode.MISSION:
            self._enter(Mode.HOLD if not items else Mode.MISSION, None)
        return Result.accept()

    def mission_clear(self) -> Result:
        return self.mission_set([])

    def mission_start(self, seq: int | None = None) -> Result:
        if seq is not None:
            r = self.mission_set_current(seq)
            if not r.ok:
                return r
        if self.mode == Mode.MISSION:
            return Result.accept()
        return self.set_mode(Mode.MISSION)

    def mission_set_current(self, seq: int) -> Result:
        if not 0 <= seq < len(self.mission_items):
            return self._refuse(f"Mission item {seq} does not exist ({len(self.mission_items)} items)")
        self.mission_current = seq
        if self.mode == Mode.MISSION and self.state is not None and self.armed:
            self.task = ms.MissionTask()
            self.task.enter(self, self.state)
        elif self.mission_state == ms.COMPLETE:
            self.mission_state = ms.NOT_STARTED
        return Result.accept()

    # --- offboard and sticks ----------------------------------------------------------
    def offboard_setpoint(self, sp: OffboardSetpoint) -> None:
        self.offboard = sp
        self.last_setpoint_us = sp.t_us

    def manual_control(self, roll: float, pitch: float, yaw: float, throttle: float) -> None:
        """Sticks in [-1, 1]: roll + right, pitch + forward, yaw + right, throttle -1 min."""
        k = self.sticks
        c = lambda v: 0.0 if not math.isfinite(v) else max(-1.0, min(1.0, v))  # noqa: E731
        k.roll, k.pitch, k.yaw = c(roll), c(pitch), c(yaw)
        k.throttle = c(throttle) if math.isfinite(throttle) else -1.0
        k.t_us = self.t_us
