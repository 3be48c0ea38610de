"""Landed or in the air, and when to disarm on the ground (PX4's land detector state and
COM_DISARM_LAND / COM_DISARM_PRFLT): the commander's ground state, one owner.

Takeoff is detected from the height (LIFTOFF_HEIGHT above the ground and off it), landing
by the land detector (sitl/control/land_detector.py) on the controller's view. No I/O.
"""
from __future__ import annotations

from sitl.control.land_detector import LandDetector

LIFTOFF_HEIGHT = 0.3            # [m] above the ground: in the air


class GroundState:
    """landed: the commander's belief; took_off: since arming; landed_t [s]: time on the
    ground since the last touchdown (while armed); t_armed_us: sim time of arming."""

    def __init__(self, params, hover_thrust: float) -> None:
        """hover_thrust: m g [N] (the land detector's reference)."""
        self.params = params
        self.detector = LandDetector(hover_thrust)
        self.detector.configure(params)
        self.landed = True
        self.took_off = False
        self.landed_t = 0.0
        self.t_armed_us = 0

    def configure(self) -> None:
        """Parameters changed."""
        self.detector.configure(self.params)

    def disarmed(self, on_ground: bool) -> None:
        """Disarmed: landed is the ground truth (nothing to detect)."""
        self.landed = on_ground

    def armed(self, t_us: int, on_ground: bool) -> None:
        self.t_armed_us = t_us
        self.took_off = False
        self.landed_t = 0.0
        self.landed = on_ground
        self.detector.reset(on_ground)

    def step(self, st, thrust_cmd: float, landing: bool, dt: float) -> str | None:
        """One outer-loop step while armed. st: VehicleState; thrust_cmd [N]: the last
        collective; landing: the setpoint asked to touch down; dt [s]. Returns "takeoff",
        "landed" or None."""
        what = None
        if self.landed:
            if -st.pos_ned[2] > LIFTOFF_HEIGHT and not st.on_ground:
                self.landed = False
                self.took_off = True
                self.detector.reset(False)
                what = "takeoff"
        elif self.detector.update(st.v_ned, thrust_cmd, landing, dt):
            self.landed = True
            self.detector.reset(True)
            what = "landed"
        self.landed_t = self.landed_t + dt if self.landed else 0.0
        return what

    def disarm_reason(self, t_us: int) -> str | None:
        """Why to disarm now (landed long enough, or no takeoff after arming), or None."""
        if not self.landed:
            return None
        p = self.params
        if self.took_off:
            lim = p["COM_DISARM_LAND"]
            if lim >= 0.0 and self.landed_t >= lim:
                return "Disarmed after landing"
        else:
            lim = p["COM_DISARM_PRFLT"]
            if lim > 0.0 and t_us - self.t_armed_us >= lim * 1e6:
                return "Disarmed: no takeoff within COM_DISARM_PRFLT"
        return None
