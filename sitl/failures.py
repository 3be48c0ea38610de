"""Injected failures, owned by the vehicle: motor effectiveness (Lambda, the paper's fault
model) and PX4's sensor and system failures (MAV_CMD_INJECT_FAILURE). No I/O: the MAVLink
command handler checks its fields and calls `Failures.inject`; every change is an event.

Motors: SIM_MOTn_LAMBDA is the fault; a write of it is applied on the next physics step,
and a timed fault (duration > 0) restores the previous value after that much SIM time (the
exact step), whatever the client's latency or the --speed. A later write of the parameter
cancels the restore (last write wins).

Sensors and systems (what PX4's simulator and modules implement; the others UNSUPPORTED):

    unit            types                 effect here
    GYRO, ACCEL     OFF, STUCK            the IMU sample stops (OFF) or repeats (STUCK)
    MAG, BARO       OFF, STUCK            likewise for its sample, health bit cleared
    GPS             OFF, STUCK, WRONG     no fix / frozen / position 20 m off (param4 [m])
    BATTERY         OFF, WRONG            unhealthy, empty / just below BAT_CRIT_THR -> failsafe
    RC_SIGNAL       OFF                   MANUAL_CONTROL ignored -> manual-control loss
    MAVLINK_SIGNAL  OFF                   MAVLink ignored (but INJECT_FAILURE) -> link loss

OK (type 0) clears a unit. param5 (a sitl extension, as for motors): the failure clears by
itself after that many sim seconds.
"""
from __future__ import annotations

from typing import Callable

from sitl.api import Severity
# the units, types and instances PX4 takes (re-exported: one table, beside the sensors)
from sitl.sensors.failure_types import (ACCEL, BARO, BATTERY, DELAYED, GARBAGE, GPS,  # noqa: F401
                                        GPS_WRONG_M, GYRO, INSTANCES, INTERMITTENT, MAG,
                                        MAVLINK_SIGNAL, MOTOR, OFF, OK, RC_SIGNAL, SLOW,
                                        STUCK, TYPE_NAMES, TYPES, UNIT_NAMES, WRONG, supported)

_LAMBDA = {f"SIM_MOT{i}_LAMBDA": i for i in (1, 2, 3, 4)}
NEVER = 1 << 62        # [us] no timed failure pending

# PX4's texts for a failure on / cleared, where it has one (others: ours)
_TEXT = {GPS: "GPS", MAG: "Compass", BARO: "Baro", GYRO: "Gyro", ACCEL: "Accel",
         BATTERY: "Battery", RC_SIGNAL: "RC signal", MAVLINK_SIGNAL: "MAVLink signal"}


class Failures:
    """The vehicle's injected failures. ``params``: its ParamStore; ``model``: the plant
    (`set_lambda`); ``emit``: the vehicle's event function."""

    def __init__(self, params, model, emit: Callable[..., None]):
        self.params, self.model, self.emit = params, model, emit
        self.pending_lambda: dict[int, float] = {}
        # Timed motor faults: motor -> (t_us when it ends, lambda to restore).
        self._fault_end: dict[int, tuple[int, float]] = {}
        self._restoring = False
        # unit -> (type, t_us when it ends or NEVER, value): the active sensor/system ones
        self.active: dict[int, tuple[int, int, float]] = {}
        self.next_end_us = NEVER
        # what the vehicle does about them (`sitl.failure_reactions.Reactions`, a layer
        # above: set by the vehicle)
        self.reactions = None
        params.subscribe(self._on_param)
        for name, i in _LAMBDA.items():
            if params[name] != 1.0:
                self.pending_lambda[i] = params[name]

    # --- motors ---------------------------------------------------------------------
    def _on_param(self, name: str, value) -> None:
        i = _LAMBDA.get(name)
        if i is not None:
            self.pending_lambda[i] = float(value)
            if not self._restoring and self._fault_end.pop(i, None) is not None:
                self._update_next()

    def set_fault(self, t_us: int, motor: int, lam: float, duration_s: float = 0.0) -> str | None:
        """Motor `motor` (1..4) effectiveness lam from the next step; with duration_s > 0
        [s sim] the previous value comes back after that much sim time. Returns None, or
        the reason the value was refused (nothing changed then)."""
        name = f"SIM_MOT{motor}_LAMBDA"
        if name not in _LAMBDA:
            return f"no motor {motor}"
        # A glitch during a glitch restores what was there before the first one.
        prev = self._fault_end.get(motor, (0, self.params[name]))[1]
        err = self.params.set(name, lam)
        if err is None and duration_s > 0.0:
            self._fault_end[motor] = (t_us + int(round(duration_s * 1e6)), float(prev))
            self._update_next()
        return err

    def apply_lambda(self) -> None:
        """Pending Lambda writes -> the model (one event per motor that changes)."""
        model = self.model
        for i, lam in sorted(self.pending_lambda.items()):
            if lam != model.lam[i - 1]:
                model.set_lambda(i, lam)
                text = (f"motor {i} effectiveness cleared" if lam == 1.0
                        else f"motor {i} effectiveness {lam:.2f}")
                self.emit(Severity.WARNING if lam < 1.0 else Severity.INFO, text, "fault",
                          motor=i, lam=lam)
        self.pending_lambda.clear()

    def end_due(self, t_us: int) -> None:
        """End the timed failures due at t_us [us]."""
        due = [(i, lam) for i, (t, lam) in self._fault_end.items() if t <= t_us]
        self._restoring = True
        try:
            for i, lam in due:
                del self._fault_end[i]
                self.params.set(f"SIM_MOT{i}_LAMBDA", lam)
        finally:
            self._restoring = False
        for unit in [u for u, (_, t, _) in self.active.items() if t <= t_us]:
            self._clear(unit)
        self._update_next()

    def _update_next(self) -> None:
        self.next_end_us = min([t for t, _ in self._fault_end.values()]
                               + [t for _, t, _ in self.active.values()], default=NEVER)

    # --- sensors and systems ---------------------------------------------------------
    def inject(self, t_us: int, unit: int, ftype: int, value: float = 0.0,
               duration_s: float = 0.0) -> None:
        """Inject (or, with OK, clear) a sensor or system failure; the caller checked the
        unit and type (`supported`). value: GPS WRONG offset [m]; duration_s [s sim]."""
        if ftype == OK:
            if unit in self.active:
                self._clear(unit)
                self._update_next()
            return
        end = NEVER if duration_s <= 0.0 else t_us + int(round(duration_s * 1e6))
        if ftype == WRONG and unit == GPS and not value:
            value = GPS_WRONG_M
        self.active[unit] = (ftype, end, float(value))
        self._update_next()
        what = f"{_TEXT.get(unit, UNIT_NAMES[unit])} failure injected: {TYPE_NAMES[ftype]}"
        self.emit(Severity.CRITICAL, what, "fault", unit=UNIT_NAMES[unit],
                  type=TYPE_NAMES[ftype], on=True)

    def _clear(self, unit: int) -> None:
        ftype = self.active.pop(unit)[0]
        self.emit(Severity.INFO, f"{_TEXT.get(unit, UNIT_NAMES[unit])} failure cleared",
                  "fault", unit=UNIT_NAMES[unit], type=TYPE_NAMES[ftype], on=False)

    def type_of(self, unit: int) -> int:
        """The active failure type of ``unit`` (OK: none)."""
        f = self.active.get(unit)
        return OK if f is None else f[0]

    def value_of(self, unit: int) -> float:
        """The value given with the active failure of ``unit`` (GPS WRONG: offset [m])."""
        f = self.active.get(unit)
        return 0.0 if f is None else f[2]

    def names(self) -> tuple[str, ...]:
        """The active sensor/system failures as "unit:type" (motors are ``state.lam``)."""
        return tuple(sorted(f"{UNIT_NAMES[u]}:{TYPE_NAMES[t]}" for u, (t, _, _) in
                            self.active.items()))
