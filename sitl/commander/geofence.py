"""The geofence breach monitor (PX4's navigator geofence check with GF_ACTION and
GF_PREDICT) for the stored fence (sitl/mission/fence.py), and the pre-arm check "vehicle
outside geofence". GF_MAX_HOR_DIST / GF_MAX_VER_DIST stay with the failsafe monitor
(sitl/failsafe.py); both report through SYS_STATUS' geofence bits.

`step` runs at the outer-loop rate, right after the physics step, so a breach is seen
within one outer-loop period of the crossing. With GF_PREDICT the point where the vehicle
would stop braking at 0.8 MPC_ACC_HOR (plus one period of travel) is checked too: the
breach fires before the crossing and Hold stops at the fence, as PX4's pre-emptive
geofence does. One breach per episode; it ends when the vehicle (and its stopping point)
are back inside. Hold on a breach holds at the stopping point (the commander's goto),
never turning back to a point already behind.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from sitl.api import Severity
from sitl.failsafe import Action, Failsafe

_GF_ACT = {0: None, 1: Action.NONE, 2: Action.HOLD, 3: Action.RTL, 4: Action.TERMINATE,
           5: Action.LAND}
_TEXT = {Action.NONE: "warning", Action.HOLD: "Hold", Action.RTL: "Return",
         Action.LAND: "Land", Action.TERMINATE: "terminate"}
# FENCE_BREACH, FENCE_MITIGATE
BREACH_NONE, BREACH_BOUNDARY = 0, 3
MITIGATE_UNKNOWN, MITIGATE_NONE, MITIGATE_ENABLED = 0, 1, 2
# The prediction brakes at this fraction of MPC_ACC_HOR: the vehicle lags its braking
# setpoint by a few tenths of a metre, which must not carry it past the fence.
PREDICT_ACC = 0.8


class FenceStatus(NamedTuple):
    """FENCE_STATUS: breached now, breaches so far, the last breach's FENCE_BREACH type,
    its sim time [ms since boot] and FENCE_MITIGATE."""
    breached: bool
    count: int
    breach_type: int
    t_ms: int
    mitigation: int


def arm_refusal(fence, params, st) -> str | None:
    """PX4's pre-arm geofence check: armed only inside (GF_ACTION 0 disables it)."""
    if st is None or not fence.has_areas or _GF_ACT.get(params["GF_ACTION"]) is None:
        return None
    n, e, _ = st.pos_ned
    return None if fence.inside(n, e) else "vehicle outside geofence"


class GeofenceMonitor:
    def __init__(self) -> None:
        self.breached = False     # in a breach episode now (fired, not yet back inside)
        self.outside = False      # the vehicle is outside the fence now
        self.count = 0
        self.breach_t_us = 0
        self.action = None        # Action of the last breach

    def reset(self) -> None:
        """A new fence was stored: a breach of the old one is over."""
        self.breached = self.outside = False

    def status(self, fence) -> FenceStatus:
        mit = (MITIGATE_UNKNOWN if self.action is None else
               MITIGATE_NONE if self.action == Action.NONE else MITIGATE_ENABLED)
        return FenceStatus(self.outside, self.count,
                           BREACH_BOUNDARY if self.count else BREACH_NONE,
                           self.breach_t_us // 1000, mit)

    def step(self, t_us: int, st, in_air: bool, fence, params, lim, dt: float) -> list[Failsafe]:
        """The breach that fires now (at most one). st: VehicleState; in_air: armed and
        flying; fence: FenceStore; lim: the tasks' Limits (MPC_ACC_HOR); dt: the outer
        period [s]."""
        act = _GF_ACT.get(params["GF_ACTION"])
        n, e, _ = st.pos_ned
        self.outside = out = fence.has_areas and not fence.inside(n, e)
        if act is None or not in_air or not fence.has_areas:
            self.breached = False
            return []
        ahead = False
        if not out and params["GF_PREDICT"]:
            vn, ve, _ = st.v_ned
            v = math.hypot(vn, ve)
            k = v / (2.0 * PREDICT_ACC * lim.acc_hor) + dt if v > 0.0 else 0.0
            ahead = not fence.inside(n + vn * k, e + ve * k)
        if not (out or ahead):
            self.breached = False
            return []
        if self.breached:
            return []
        self.breached = True
        self.count += 1
        self.breach_t_us = t_us
        self.action = act
        what = "breached" if out else "ahead"
        return [Failsafe("geofence", act, Severity.CRITICAL,
                         f"Geofence {what}: failsafe {_TEXT[act]}")]
