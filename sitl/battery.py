"""A simple flight battery: charge counting, voltage from the state of charge, current from
the motors' thrust. Plain floats (it steps with the physics).

Model (all per pack unless noted):
- state of charge ``soc`` = soc_start - consumed / capacity, clamped to [0, 1];
- open-circuit cell voltage from a LiPo-shaped curve between BAT1_V_EMPTY (soc 0) and
  BAT1_V_CHARGED (soc 1): ``ocv = v_empty + u(soc) (v_charged - v_empty)`` with the
  normalised curve `_OCV_CURVE`;
- motor power from momentum theory: the induced power of a rotor grows as T^1.5 at fixed
  disk area, so ``P = P_hover * sum(T_i^1.5) / (4 (m g / 4)^1.5)``; P_hover is calibrated by
  BAT1_I_HOVER, the total battery current at hover thrust at the mid-charge voltage
  ``V_ref = n (v_charged + v_empty) / 2``: ``P_hover = (I_hover - I_idle) V_ref``;
- terminal voltage with internal resistance R = n * BAT1_R_INTERNAL:
  ``V = E - R I`` and ``I = P / V + I_idle`` (constant-power load), solved in closed form
  ``V = (E' + sqrt(E'^2 - 4 R P)) / 2`` with ``E' = E - R I_idle``.
The model does not cut the motors at 0 %: the failsafes land the vehicle long before.
"""
from __future__ import annotations

import math
from typing import Any

# soc -> normalised open-circuit voltage u in [0, 1] (steep at both ends, flat plateau).
_OCV_CURVE = ((0.0, 0.0), (0.05, 0.30), (0.10, 0.45), (0.20, 0.55), (0.30, 0.60),
              (0.40, 0.64), (0.50, 0.68), (0.60, 0.73), (0.70, 0.79), (0.80, 0.86),
              (0.90, 0.93), (1.00, 1.0))

# MAV_BATTERY_CHARGE_STATE
CHARGE_OK, CHARGE_LOW, CHARGE_CRITICAL, CHARGE_EMERGENCY = 1, 2, 3, 4

_PARAM_NAMES = ("BAT1_N_CELLS", "BAT1_CAPACITY", "BAT1_V_CHARGED", "BAT1_V_EMPTY",
                "BAT1_I_HOVER", "BAT1_R_INTERNAL")
_TAU_AVG = 10.0  # [s] time constant of the average current used for time_remaining


def ocv_fraction(soc: float) -> float:
    """Normalised open-circuit voltage u(soc), piecewise linear, soc clamped to [0, 1]."""
    if soc <= 0.0:
        return 0.0
    if soc >= 1.0:
        return 1.0
    prev_s, prev_u = _OCV_CURVE[0]
    for s, u in _OCV_CURVE[1:]:
        if soc <= s:
            return prev_u + (u - prev_u) * (soc - prev_s) / (s - prev_s)
        prev_s, prev_u = s, u
    return 1.0


class Battery:
    """One battery pack. Read-outs after each `step`: ``voltage`` [V] (terminal),
    ``current`` [A], ``consumed_mah`` [mAh], ``energy_j`` [J], ``soc`` / ``remaining`` [1],
    ``time_remaining`` [s] (0 when unknown), ``cell_voltage`` [V]."""

    def __init__(self, n_cells: int = 4, capacity_mah: float = 5000.0,
                 v_charged: float = 4.2, v_empty: float = 3.5, i_hover: float = 8.0,
                 r_internal: float = 0.005, hover_thrust: float = 4.905,
                 soc_start: float = 1.0, idle_current: float = 0.3):
        self.hover_thrust = float(hover_thrust)  # [N] total thrust at hover, m g
        self.soc_start = float(soc_start)
        self.idle_current = float(idle_current)
        self.consumed_mah = 0.0
        self.energy_j = 0.0
        self.current = self.idle_current
        self._i_avg = 0.0
        self.set_params(n_cells=n_cells, capacity_mah=capacity_mah, v_charged=v_charged,
                        v_empty=v_empty, i_hover=i_hover, r_internal=r_internal)
        self.soc = self.soc_start
        self.voltage = self._terminal_voltage(0.0)

    # --- construction from config and params ------------------------------------------
    @classmethod
    def from_config(cls, cfg: Any, params: Any | None = None) -> "Battery":
        """Build from a `sitl.config.Config` (``battery.*``, ``vehicle.mass``/``g``) and the
        BAT1_* values of ``params`` (a ParamStore; falls back to ``cfg.params``). Keeps
        following the BAT1_* params if ``params`` is given."""
        src = params if params is not None else cfg.params
        b = cls(n_cells=src["BAT1_N_CELLS"], capacity_mah=src["BAT1_CAPACITY"],
                v_charged=src["BAT1_V_CHARGED"], v_empty=src["BAT1_V_EMPTY"],
                i_hover=src["BAT1_I_HOVER"], r_internal=src["BAT1_R_INTERNAL"],
                hover_thrust=cfg["vehicle.mass"] * cfg["vehicle.g"],
                soc_start=cfg["battery.soc_start"], idle_current=cfg["battery.idle_current"])
        if params is not None:
            params.subscribe(b._on_param)
        return b

    def _on_param(self, name: str, value: Any) -> None:
        if name not in _PARAM_NAMES:
            return
        key = {"BAT1_N_CELLS": "n_cells", "BAT1_CAPACITY": "capacity_mah",
               "BAT1_V_CHARGED": "v_charged", "BAT1_V_EMPTY": "v_empty",
               "BAT1_I_HOVER": "i_hover", "BAT1_R_INTERNAL": "r_internal"}[name]
        self.set_params(**{key: value})

    def set_params(self, n_cells: int | None = None, capacity_mah: float | None = None,
                   v_charged: float | None = None, v_empty: float | None = None,
                   i_hover: float | None = None, r_internal: float | None = None) -> None:
        """Change pack constants at runtime; the charge already used is kept (so a smaller
        capacity means a lower state of charge)."""
        if n_cells is not None:
            self.n_cells = max(1, int(n_cells))
        if capacity_mah is not None:
            self.capacity_mah = max(1e-3, float(capacity_mah))
        if v_charged is not None:
            self.v_charged = float(v_charged)
        if v_empty is not None:
            self.v_empty = float(v_empty)
        if i_hover is not None:
            self.i_hover = float(i_hover)
        if r_internal is not None:
            self.r_internal = max(0.0, float(r_internal))
        n = self.n_cells
        self._r_pack = n * self.r_internal
        v_ref = n * 0.5 * (self.v_charged + self.v_empty)
        p_hover = max(0.0, self.i_hover - self.idle_current) * v_ref  # [W]
        per_motor = self.hover_thrust / 4.0
        # P = k * sum(T_i^1.5): k from the hover point
        self._k_power = p_hover / (4.0 * per_motor ** 1.5) if per_motor > 0.0 else 0.0
        self.soc = self._soc()

    # --- stepping -----------------------------------------------------------------------
    def _soc(self) -> float:
        s = self.soc_start - self.consumed_mah / self.capacity_mah
        return 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)

    def _terminal_voltage(self, p_motors: float) -> float:
        e = self.n_cells * (self.v_empty + ocv_fraction(self.soc) * (self.v_charged - self.v_empty))
        r = self._r_pack
        if r <= 0.0:
            return e
        e1 = e - r * self.idle_current
        disc = e1 * e1 - 4.0 * r * p_motors
        # beyond the pack's maximum power: the voltage collapses to the maximum-power point
        return 0.5 * (e1 + math.sqrt(disc)) if disc > 0.0 else 0.5 * e1

    def motor_power(self, f: tuple[float, float, float, float]) -> float:
        """Electrical power [W] drawn by the motors for per-motor thrusts ``f`` [N]."""
        k = self._k_power
        s = 0.0
        for fi in f:
            if fi > 0.0:
                s += fi * math.sqrt(fi)
        return k * s

    def step(self, f: tuple[float, float, float, float], dt: float) -> None:
        """Advance ``dt`` [s] with the motors producing thrusts ``f`` [N] (f_actual)."""
        p = self.motor_power(f)
        v = self._terminal_voltage(p)
        i = (p / v if v > 0.0 else 0.0) + self.idle_current
        self.voltage = v
        self.current = i
        self.consumed_mah += i * dt / 3.6  # 1 mAh = 3.6 A s
        self.energy_j += v * i * dt
        a = dt / _TAU_AVG
        self._i_avg += (i - self._i_avg) * (a if a < 1.0 else 1.0)
        self.soc = self._soc()

    # --- read-outs ------------------------------------------------------------------------
    @property
    def remaining(self) -> float:
        """Remaining charge [0..1] (the true state of charge)."""
        return self.soc

    @property
    def cell_voltage(self) -> float:
        return self.voltage / self.n_cells

    @property
    def time_remaining(self) -> float:
        """[s] at the recent average current; 0 when not yet known."""
        if self._i_avg <= 1e-6:
            return 0.0
        return self.soc * self.capacity_mah * 3.6 / self._i_avg

    def charge_state(self, low_thr: float, crit_thr: float, emerg_thr: float) -> int:
        """MAV_BATTERY_CHARGE_STATE for the given thresholds (PX4 BAT_*_THR)."""
        r = self.soc
        if r < emerg_thr:
            return CHARGE_EMERGENCY
        if r < crit_thr:
            return CHARGE_CRITICAL
        if r < low_thr:
            return CHARGE_LOW
        return CHARGE_OK
