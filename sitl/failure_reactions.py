"""What the vehicle does about an injected sensor or system failure, as PX4 does (the
link and RC losses need nothing here: the inputs stop, and `sitl.failsafe` sees it):

- GPS OFF / STUCK: the estimator dead-reckons for EKF2_NOAID_TOUT (5 s, PX4's default),
  then the position is invalid; after COM_POS_FS_DELAY (1 s) the failsafe: in a mode that
  needs a position (Hold, Mission, Return, Offboard, Position without sticks) Land
  (PX4: "Descend", landing without a position), in Position mode with live sticks Altitude
  mode. GPS back: the position is valid again; the action taken is not undone.
- BATTERY OFF: battery_status unhealthy; the battery failsafe sees no charge -> its
  emergency level -> Land (`sitl.failsafe`, BAT_EMERGEN_THR; PX4's battery simulator
  forces the battery empty).
- BATTERY WRONG: the remaining charge reads just below BAT_CRIT_THR (PX4's "battery wrong"
  at SYS_FAIL_BAT_LVL's default level, Critical) -> the critical battery failsafe.

Pure: reads the `Failures`, returns `sitl.failsafe.Failsafe` decisions; the vehicle emits
and applies them like the monitor's.
"""
from __future__ import annotations

from sitl.api import BatteryReading, Mode, Severity
from sitl.failsafe import Action, Failsafe
from sitl.failures import BATTERY, GPS, OFF, STUCK, WRONG

NOAID_TOUT_US = 5_000_000     # [us] EKF2_NOAID_TOUT default: dead reckoning this long
POS_FS_DELAY_US = 1_000_000   # [us] COM_POS_FS_DELAY default
WRONG_BELOW = 0.01            # [1] PX4's trigger margin under the threshold (battery WRONG)
CHARGE_CRITICAL, CHARGE_UNHEALTHY = 3, 6   # MAV_BATTERY_CHARGE_STATE
_NEEDS_POSITION = (Mode.HOLD, Mode.MISSION, Mode.RTL, Mode.OFFBOARD, Mode.POSCTL,
                   Mode.TAKEOFF)


class Reactions:
    """State of the reactions: since when the position is dead-reckoned, and the latches."""

    def __init__(self):
        self.gps_lost_us: int | None = None
        self.pos_invalid = False
        self._fired = False

    def battery_remaining(self, failures, remaining: float, crit_thr: float = 0.07) -> float:
        """What the battery reports and its failsafe sees [1]: no charge when the battery
        is OFF, just below crit_thr [1] (BAT_CRIT_THR) when WRONG."""
        t = failures.type_of(BATTERY)
        if t == OFF:
            return 0.0
        return min(remaining, crit_thr - WRONG_BELOW) if t == WRONG else remaining

    def step(self, failures, t_us: int, commander, in_air: bool,
             sticks_live: bool) -> list[Failsafe]:
        """The decisions at sim time t_us [us]; Altitude mode (no Failsafe action for
        it) is set on ``commander`` here."""
        out: list[Failsafe] = []
        armed, mode = commander.armed, commander.mode
        lost = failures.type_of(GPS) in (OFF, STUCK)
        if not lost:
            if self.pos_invalid:
                out.append(Failsafe("position_regained", Action.NONE, Severity.INFO,
                                    "GPS regained: position valid"))
            self.gps_lost_us, self.pos_invalid, self._fired = None, False, False
            return out
        if self.gps_lost_us is None:
            self.gps_lost_us = t_us
            out.append(Failsafe("gps_lost", Action.NONE, Severity.WARNING,
                                "GPS lost: dead reckoning"))
        dt = t_us - self.gps_lost_us
        if not self.pos_invalid and dt >= NOAID_TOUT_US:
            self.pos_invalid = True
            out.append(Failsafe("position_lost", Action.NONE, Severity.CRITICAL,
                                "Local position estimate invalid"))
        if (self.pos_invalid and not self._fired and dt >= NOAID_TOUT_US + POS_FS_DELAY_US
                and armed and in_air and mode in _NEEDS_POSITION):
            self._fired = True
            if mode == Mode.POSCTL and sticks_live:
                commander.set_mode(Mode.ALTCTL)
                out.append(Failsafe("position_lost", Action.NONE, Severity.CRITICAL,
                                    "Failsafe: no position, Altitude mode"))
            else:
                out.append(Failsafe("position_lost", Action.LAND, Severity.CRITICAL,
                                    "Failsafe: no position, descending"))
        return out


# ESTIMATOR_STATUS flags (ESTIMATOR_STATUS_FLAGS, common.xml)
_ATT, _VH, _VV, _PHR, _PHA, _PVA = 1, 2, 4, 8, 16, 32
_PRED_REL, _PRED_ABS, _GLITCH = 256, 512, 1024
_ALL_OK = _ATT | _VH | _VV | _PHR | _PHA | _PVA | _PRED_REL | _PRED_ABS


def estimator_flags(reactions: Reactions, failures) -> int:
    """What PX4's estimator reports in ESTIMATOR_STATUS.flags: all solutions valid; no
    horizontal position (nor its prediction) once GPS loss outlasted EKF2_NOAID_TOUT;
    GPS_GLITCH while a WRONG GPS is rejected by the gate."""
    if not failures.active:
        return _ALL_OK
    flags = _ALL_OK
    if reactions.pos_invalid:
        flags &= ~(_VH | _PHR | _PHA | _PRED_REL | _PRED_ABS)
    if failures.type_of(GPS) == WRONG:
        flags |= _GLITCH
    return flags


def battery_reading(battery, params, failures) -> BatteryReading:
    """What BATTERY_STATUS reports (`sitl.api.BatteryReading`): the battery, or as its
    failure makes it (OFF: unhealthy; WRONG: the charge just below BAT_CRIT_THR, critical)."""
    b, p, ft = battery, params, failures.type_of(BATTERY)
    if ft == WRONG:
        rem = failures.reactions.battery_remaining(failures, b.remaining, p["BAT_CRIT_THR"])
        return BatteryReading(b.voltage, b.current, rem, b.consumed_mah, b.energy_j,
                              b.time_remaining, CHARGE_CRITICAL)
    return BatteryReading(b.voltage, b.current, b.remaining, b.consumed_mah, b.energy_j,
                          b.time_remaining, CHARGE_UNHEALTHY if ft else b.charge_state(
                              p["BAT_LOW_THR"], p["BAT_CRIT_THR"], p["BAT_EMERGEN_THR"]))
