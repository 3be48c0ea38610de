"""PX4-style failsafe monitor: a pure function of what it is given (no I/O, no clock).

Each check fires once per episode and says why (a `Failsafe` with an action and a
STATUSTEXT-sized text, <= 50 chars). An episode ends when its condition clears (link
regained, setpoints resume or the mode leaves OFFBOARD, back inside the fence, battery
charged above the threshold again) or, for a crash, when the vehicle is armed again.
Regaining the data link is reported, but the action taken is never undone.

Checks and their PX4 parameters (sitl/paramdefs/failsafe.py):
- data-link loss: no GCS HEARTBEAT for COM_DL_LOSS_T while armed -> NAV_DLL_ACT;
- offboard loss: no setpoint for COM_OF_LOSS_T in OFFBOARD -> COM_OBL_RC_ACT;
- manual-control loss: no MANUAL_CONTROL for COM_RC_LOSS_T in a stick-driven mode ->
  NAV_RCL_ACT (0: the commander takes the sticks as centred);
- battery: remaining < BAT_LOW_THR -> COM_LOW_BAT_ACT; < BAT_CRIT_THR or
  < BAT_EMERGEN_THR -> Land;
- geofence: distance from home > GF_MAX_HOR_DIST or height > GF_MAX_VER_DIST -> GF_ACTION;
- flip: |roll| > FD_FAIL_R for FD_FAIL_R_TTRI (pitch likewise) -> disarm ("crash");
- crash: touchdown faster than SIM_CRASH_SPD -> disarm; latched until re-armed.

Real clients send at wall-clock rates (a GCS HEARTBEAT at 1 Hz, MAVSDK setpoints at
20 Hz), so at speed factors above 1 a sim-time gap alone would flag a live link: a loss
also needs GCS_WALL_GRACE_S (SETPOINT_WALL_GRACE_S, STICKS_WALL_GRACE_S) of wall time
without a message. The I/O layer passes the wall times in (`gcs_heartbeat`,
`offboard_setpoint`, `manual_control`, `wall_now`);
this module reads no clock. Without wall information the sim-time rule applies alone.

`apply` turns a Failsafe into commander calls (falling back to Land, then to a kill, if
the commander refuses the mode).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any, Protocol

from sitl.api import LandedState, Mode, Result, Severity, VehicleState


class Action(enum.IntEnum):
    NONE = 0       # report only
    HOLD = 1
    RTL = 2
    LAND = 3
    DISARM = 4     # motors off now, even in the air; stay down until re-armed
    TERMINATE = 5  # flight termination: the same here (motors off)


_DLL_ACT = {0: None, 1: Action.HOLD, 2: Action.RTL, 3: Action.LAND, 5: Action.TERMINATE,
            6: Action.DISARM}
_OBL_ACT = {0: Action.HOLD, 1: Action.HOLD, 2: Action.HOLD, 3: Action.RTL, 4: Action.LAND,
            5: Action.HOLD, 6: Action.TERMINATE, 7: Action.DISARM}
_BAT_ACT = {0: Action.NONE, 2: Action.LAND, 3: Action.RTL}
_RCL_ACT = {0: Action.NONE, 1: Action.HOLD, 2: Action.RTL, 3: Action.LAND, 5: Action.TERMINATE,
            6: Action.DISARM}
STICK_MODES = (Mode.MANUAL, Mode.STABILIZED, Mode.ALTCTL, Mode.POSCTL)
_GF_ACT = {0: None, 1: Action.NONE, 2: Action.HOLD, 3: Action.RTL, 4: Action.TERMINATE,
           5: Action.LAND}
_ACT_TEXT = {Action.NONE: "warning", Action.HOLD: "Hold", Action.RTL: "Return",
             Action.LAND: "Land", Action.DISARM: "disarming", Action.TERMINATE: "terminate"}

_PARAMS = ("COM_DL_LOSS_T", "NAV_DLL_ACT", "COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_RC_LOSS_T",
           "NAV_RCL_ACT", "BAT_LOW_THR",
           "BAT_CRIT_THR", "BAT_EMERGEN_THR", "COM_LOW_BAT_ACT", "GF_ACTION",
           "GF_MAX_HOR_DIST", "GF_MAX_VER_DIST", "FD_FAIL_R", "FD_FAIL_P", "FD_FAIL_R_TTRI",
           "FD_FAIL_P_TTRI", "SIM_CRASH_SPD")
_BAT_HYST = 0.02  # [1] a battery level re-arms only when charge rises this far above it
GCS_WALL_GRACE_S = 3.0       # [s wall] MAVSDK's own link timeout; 3 GCS heartbeat periods
SETPOINT_WALL_GRACE_S = 0.5  # [s wall] PX4 wants offboard setpoints at > 2 Hz
STICKS_WALL_GRACE_S = 1.0    # [s wall] MANUAL_CONTROL (QGC's joystick sends at ~25 Hz)


@dataclass(frozen=True)
class Failsafe:
    """One failsafe decision. kind: "datalink_lost", "datalink_regained", "offboard_lost",
    "manual_lost", "battery_low", "battery_critical", "battery_emergency", "geofence",
    "flip", "crash"."""

    kind: str
    action: Action
    severity: Severity
    text: str

    @property
    def event_kind(self) -> str:
        """Event kind for `Vehicle.emit`: "crash" for crash and flip, else "failsafe"."""
        return "crash" if self.kind in ("crash", "flip") else "failsafe"


class FailsafeMonitor:
    """Call `step` every tick (or every few ticks) with the vehicle's current facts; call
    `gcs_heartbeat` whenever a HEARTBEAT from a GCS (MAV_TYPE_GCS) arrives and
    `offboard_setpoint` for every offboard setpoint. Times are sim time [us]."""

    def __init__(self, params: Any):
        """``params``: a ParamStore (values are cached and followed through its listener)
        or any mapping of the parameter names to values (read once)."""
        self.p: dict[str, Any] = {n: params[n] for n in _PARAMS}
        if hasattr(params, "subscribe"):
            params.subscribe(self._on_param)
        self.last_gcs_hb_us: int | None = None   # None: no GCS seen yet
        self.last_setpoint_us: int | None = None
        self._gcs_wall: float | None = None      # [s] wall time of the last GCS heartbeat
        self._sp_wall: float | None = None
        self._sticks_wall: float | None = None
        self.gcs_wall_alive = False       # a GCS heartbeat within GCS_WALL_GRACE_S (wall)
        self.setpoint_wall_alive = False  # a setpoint within SETPOINT_WALL_GRACE_S (wall)
        self.sticks_wall_alive = False    # MANUAL_CONTROL within STICKS_WALL_GRACE_S (wall)
        self.link_lost = False
        self._dll_acted = False
        self._obl_fired = False
        self._rcl_fired = False
        self._bat_level = 0  # 0 ok, 1 low, 2 critical, 3 emergency (highest reported)
        self._gf_fired = False
        # [us] since when roll / pitch exceed FD_FAIL_R / FD_FAIL_P (None: within)
        self._tilt_since: dict[str, int | None] = {"roll": None, "pitch": None}
        self._was_armed = False
        self.crashed = False       # latched until re-armed: the vehicle stays down
        self.crash_reason = ""

    def _on_param(self, name: str, value: Any) -> None:
        if name in self.p:
            self.p[name] = value

    # --- inputs from the links ----------------------------------------------------------
    def gcs_heartbeat(self, t_us: int, wall_s: float | None = None) -> None:
        """A HEARTBEAT from a GCS at sim time t_us [us] (wall time wall_s [s], if known)."""
        self.last_gcs_hb_us = t_us
        if wall_s is not None:
            self._gcs_wall = wall_s
            self.gcs_wall_alive = True

    def offboard_setpoint(self, t_us: int, wall_s: float | None = None) -> None:
        self.last_setpoint_us = t_us
        if wall_s is not None:
            self._sp_wall = wall_s
            self.setpoint_wall_alive = True

    def manual_control(self, wall_s: float | None) -> None:
        """A MANUAL_CONTROL message at wall time wall_s [s] (the sim-time side is the
        commander's own stick time stamp); None: no wall information (lockstep)."""
        if wall_s is not None:
            self._sticks_wall = wall_s
            self.sticks_wall_alive = True

    def wall_now(self, wall_s: float) -> None:
        """Wall time [s] now (the I/O layer calls this after each chunk of ticks)."""
        g, sp = self._gcs_wall, self._sp_wall
        self.gcs_wall_alive = g is not None and wall_s - g < GCS_WALL_GRACE_S
        self.setpoint_wall_alive = sp is not None and wall_s - sp < SETPOINT_WALL_GRACE_S
        k = self._sticks_wall
        self.sticks_wall_alive = k is not None and wall_s - k < STICKS_WALL_GRACE_S

    # --- the checks ---------------------------------------------------------------------
    def step(self, t_us: int, state: VehicleState, armed: bool, mode: Mode,
             landed_state: LandedState | int, battery_remaining: float | None = None,
             touchdown_speed: float = 0.0, home_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
             last_setpoint_us: int | None = None,
             last_sticks_us: int | None = None) -> list[Failsafe]:
        """Return the failsafes that fire now (usually none).

        state: what the vehicle flies on (pos_ned [m], euler [rad], on_ground): the truth,
        or the onboard estimate (``estimator.source: ekf``), as PX4's failure detector and
        geofence read its estimate; landed_state: the
        commander's MAV_LANDED_STATE; battery_remaining [0..1] or None (no battery);
        touchdown_speed [m/s]: highest touchdown speed since the previous step (0 if
        none; `Quadrotor.take_touchdown_peak`), so a bounce cannot hide a hard landing; home_ned [m]: home in the same local frame;
        last_setpoint_us: the commander's latest offboard setpoint time, if it keeps one
        (else the times given to `offboard_setpoint` are used); last_sticks_us: the sim
        time of the latest MANUAL_CONTROL (None: never)."""
        out: list[Failsafe] = []
        if armed and not self._was_armed:  # re-armed: a crash no longer holds the vehicle
            self.crashed = False
            self.crash_reason = ""
        self._was_armed = armed
        in_air = armed and landed_state not in (LandedState.ON_GROUND, LandedState.UNDEFINED)

        # after a crash the vehicle is disarmed, so the others can only report
        self._check_crash(t_us, state, armed, touchdown_speed, out)
        if out:
            return out
        self._check_datalink(t_us, armed, in_air, mode, out)
        self._check_offboard(t_us, armed, mode, last_setpoint_us, out)
        self._check_manual(t_us, armed, in_air, mode, last_sticks_us, out)
        if battery_remaining is not None:
            self._check_battery(battery_remaining, in_air, out)
        self._check_geofence(state, armed, home_ned, out)
        return out

    def _check_crash(self, t_us: int, state: VehicleState, armed: bool,
                     touchdown_speed: float, out: list[Failsafe]) -> None:
        p = self.p
        if self.crashed:
            self._tilt_since = {"roll": None, "pitch": None}
            return
        spd = p["SIM_CRASH_SPD"]
        if spd > 0.0 and touchdown_speed > spd:
            self._crash(out, "crash", f"crash detected: touchdown {touchdown_speed:.1f} m/s")
            return
        if not armed:
            self._tilt_since = {"roll": None, "pitch": None}
            return
        roll, pitch = abs(state.euler[0]), abs(state.euler[1])
        for axis, angle, lim, ttri in (("roll", roll, p["FD_FAIL_R"], p["FD_FAIL_R_TTRI"]),
                                       ("pitch", pitch, p["FD_FAIL_P"], p["FD_FAIL_P_TTRI"])):
            if lim > 0 and angle > math.radians(lim):
                since = self._tilt_since[axis]
                if since is None:
                    self._tilt_since[axis] = t_us
                elif t_us - since >= ttri * 1e6:
                    self._crash(out, "flip",
                                f"crash detected: flip, {axis} {math.degrees(angle):.0f} deg")
                    return
            else:
                self._tilt_since[axis] = None

    def _crash(self, out: list[Failsafe], kind: str, text: str) -> None:
        self.crashed = True
        self.crash_reason = text
        self._tilt_since = {"roll": None, "pitch": None}
        out.append(Failsafe(kind, Action.DISARM, Severity.EMERGENCY, text))

    def _check_datalink(self, t_us: int, armed: bool, in_air: bool, mode: Mode,
                        out: list[Failsafe]) -> None:
        last = self.last_gcs_hb_us
        if last is None:
            return  # PX4 only declares a loss after it has had a link
        lost = t_us - last > self.p["COM_DL_LOSS_T"] * 1_000_000 and not self.gcs_wall_alive
        if not lost:
            if self.link_lost:
                self.link_lost = False
                out.append(Failsafe("datalink_regained", Action.NONE, Severity.INFO,
                                    "Data link regained"))
            return
        act = _DLL_ACT.get(self.p["NAV_DLL_ACT"])
        if not self.link_lost:
            self.link_lost = True
            self._dll_acted = False
            if act is None or not armed:
                out.append(Failsafe("datalink_lost", Action.NONE, Severity.WARNING,
                                    "Connection to ground station lost"))
        if self._dll_acted or not armed or act is None:
            return
        self._dll_acted = True
        if not in_air and act in (Action.HOLD, Action.RTL, Action.LAND):
            act = Action.DISARM  # armed on the ground: PX4 disarms rather than fly off
        out.append(Failsafe("datalink_lost", act, Severity.CRITICAL,
                            f"GCS connection lost: failsafe {_ACT_TEXT[act]}"))

    def _check_offboard(self, t_us: int, armed: bool, mode: Mode,
                        last_setpoint_us: int | None, out: list[Failsafe]) -> None:
        if mode != Mode.OFFBOARD:
            self._obl_fired = False
            return
        last = last_setpoint_us if last_setpoint_us is not None else self.last_setpoint_us
        lost = ((last is None or t_us - last > self.p["COM_OF_LOSS_T"] * 1_000_000)
                and not self.setpoint_wall_alive)
        if not lost:
            self._obl_fired = False
            return
        if self._obl_fired or not armed:
            return
        self._obl_fired = True
        act = _OBL_ACT[self.p["COM_OBL_RC_ACT"]]
        out.append(Failsafe("offboard_lost", act, Severity.CRITICAL,
                            f"Offboard signal lost: failsafe {_ACT_TEXT[act]}"))

    def manual_lost(self, t_us: int, last_sticks_us: int | None) -> bool:
        """No MANUAL_CONTROL for COM_RC_LOSS_T of sim time nor STICKS_WALL_GRACE_S of wall
        time (the commander then takes the sticks as centred)."""
        return ((last_sticks_us is None or last_sticks_us < 0
                 or t_us - last_sticks_us > self.p["COM_RC_LOSS_T"] * 1_000_000)
                and not self.sticks_wall_alive)

    def _check_manual(self, t_us: int, armed: bool, in_air: bool, mode: Mode,
                      last_sticks_us: int | None, out: list[Failsafe]) -> None:
        if mode not in STICK_MODES or not self.manual_lost(t_us, last_sticks_us):
            self._rcl_fired = False
            return
        if self._rcl_fired or not armed:
            return
        self._rcl_fired = True
        act = _RCL_ACT[self.p["NAV_RCL_ACT"]]
        if not in_air and act in (Action.HOLD, Action.RTL, Action.LAND):
            act = Action.DISARM  # armed on the ground: disarm rather than fly off
        out.append(Failsafe("manual_lost", act, Severity.CRITICAL,
                            f"Manual control lost: failsafe {_ACT_TEXT[act]}"))

    def _check_battery(self, remaining: float, in_air: bool, out: list[Failsafe]) -> None:
        p = self.p
        thr = (p["BAT_LOW_THR"], p["BAT_CRIT_THR"], p["BAT_EMERGEN_THR"])
        level = 3 if remaining < thr[2] else 2 if remaining < thr[1] else 1 if remaining < thr[0] else 0
        # charge back above a level (recharged, or capacity raised): that level re-arms
        while self._bat_level > 0 and remaining > thr[self._bat_level - 1] + _BAT_HYST:
            self._bat_level -= 1
        if level <= self._bat_level:
            return
        self._bat_level = level
        pct = max(0.0, remaining) * 100.0
        if level == 1:
            act = _BAT_ACT[p["COM_LOW_BAT_ACT"]]
            kind, sev, what = "battery_low", Severity.WARNING, "Low battery"
        else:
            act = Action.LAND
            kind, sev, what = (("battery_critical", Severity.CRITICAL, "Critical battery")
                               if level == 2 else
                               ("battery_emergency", Severity.EMERGENCY, "Emergency battery"))
        if not in_air:
            act = Action.NONE
        out.append(Failsafe(kind, act, sev, f"{what} {pct:.0f}%: failsafe {_ACT_TEXT[act]}"))

    def geofence_status(self) -> tuple[bool, bool]:
        """(enabled, breached): a geofence action and limit are set; the vehicle is outside
        it now (for SYS_STATUS' MAV_SYS_STATUS_GEOFENCE bits)."""
        p = self.p
        on = _GF_ACT.get(p["GF_ACTION"]) is not None and (p["GF_MAX_HOR_DIST"] > 0.0
                                                         or p["GF_MAX_VER_DIST"] > 0.0)
        return on, on and self._gf_fired

    def _check_geofence(self, state: VehicleState, armed: bool,
                        home_ned: tuple[float, float, float], out: list[Failsafe]) -> None:
        p = self.p
        act = _GF_ACT.get(p["GF_ACTION"])
        hmax, vmax = p["GF_MAX_HOR_DIST"], p["GF_MAX_VER_DIST"]
        if act is None or (hmax <= 0.0 and vmax <= 0.0) or not armed:
            self._gf_fired = False
            return
        n, e, d = state.pos_ned
        hor = math.hypot(n - home_ned[0], e - home_ned[1])
        up = home_ned[2] - d
        what = ""
        if hmax > 0.0 and hor > hmax:
            what = f"horizontal {hor:.0f} m"
        elif vmax > 0.0 and up > vmax:
            what = f"vertical {up:.0f} m"
        if not what:
            self._gf_fired = False
            return
        if self._gf_fired:
            return
        self._gf_fired = True
        out.append(Failsafe("geofence", act, Severity.CRITICAL,
                            f"Geofence {what}: failsafe {_ACT_TEXT[act]}"))


# --- applying a decision ------------------------------------------------------------------
_MODE_OF = {Action.HOLD: Mode.HOLD, Action.RTL: Mode.RTL, Action.LAND: Mode.LAND}


class Controls(Protocol):
    """What `apply` uses of the commander (sitl.commander.Commander provides it)."""
    armed: bool
    mode: Mode
    state: VehicleState | None     # the state of the commander's latest update (None: none yet)

    def kill(self) -> Result: ...
    def hold(self) -> Result: ...
    def rtl(self) -> Result: ...
    def land(self) -> Result: ...
    def goto(self, n: float, e: float, d: float, yaw: float | None = None) -> Result: ...


def apply(fs: Failsafe, commander: Controls) -> Result:
    """Carry out ``fs.action`` on the commander. A refused Hold/Return falls back to Land,
    a refused Land to a kill (PX4's fallback order ends in termination)."""
    act = fs.action
    if act == Action.NONE:
        return Result.accept()
    if act in (Action.DISARM, Action.TERMINATE):
        if not commander.armed:
            return Result.accept("already disarmed")
        return commander.kill()
    target = _MODE_OF[act]
    mode = commander.mode
    st = commander.state
    if act == Action.HOLD and mode == Mode.HOLD and st is not None:
        # Hold may be flying to a reposition target: stop here instead
        return commander.goto(*st.pos_ned)
    if mode == target or (act == Action.RTL and mode == Mode.LAND):
        return Result.accept("already there")
    res = {Action.HOLD: commander.hold, Action.RTL: commander.rtl,
           Action.LAND: commander.land}[act]()
    if res.ok or act == Action.LAND:
        if not res.ok:
            return commander.kill()
        return res
    res = commander.land()
    return res if res.ok else commander.kill()
