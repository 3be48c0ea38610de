"""Multicopter land detector (PX4 MulticopterLandDetector, simplified): three stages —
ground contact, maybe landed, landed — each held for a third of LNDMC_TRIG_TIME.

Ground contact: the vehicle wants to descend (a landing setpoint) but its vertical speed
stays below LNDMC_Z_VEL_MAX and the collective is below hover; maybe landed: additionally
almost no horizontal motion and the collective well below hover; landed: maybe landed
held. Works on the controller's view (state + commanded thrust), not on the physics'
contact flag, as PX4 cannot see the ground either.

It runs in every mode, as PX4's: "wants to descend" is the commanded descent of PX4's
climb-rate controlled modes (Land and the land legs, the manual modes' throttle low, an
Offboard position on the ground flown down), and always true where no climb rate is
controlled (Offboard attitude or rates: low thrust and no motion alone mean landed).
"""
from __future__ import annotations

import math


class LandDetector:
    def __init__(self, hover_thrust: float) -> None:
        self.hover = hover_thrust     # [N] m g
        self.trig_time = 1.0          # [s]
        self.z_vel_max = 0.25         # [m/s]
        self.reset(True)

    def configure(self, params) -> None:
        self.trig_time = params["LNDMC_TRIG_TIME"]
        self.z_vel_max = params["LNDMC_Z_VEL_MAX"]

    def reset(self, landed: bool) -> None:
        self.landed = landed
        self.maybe_landed = landed
        self.ground_contact = landed
        self._t = [0.0, 0.0, 0.0]

    def update(self, v_ned, thrust: float, landing: bool, dt: float) -> bool:
        """v_ned [m/s]; thrust: commanded collective [N]; landing: the setpoint asks to
        descend onto the ground. Returns ``landed``."""
        stage_t = self.trig_time / 3.0
        vx, vy, vz = v_ned
        contact = landing and abs(vz) < self.z_vel_max and thrust < 0.95 * self.hover
        maybe = contact and math.hypot(vx, vy) < 1.0 and thrust < 0.9 * self.hover
        conds = (contact, maybe and self.ground_contact, self.maybe_landed)
        out = []
        for i, c in enumerate(conds):
            self._t[i] = self._t[i] + dt if c else 0.0
            out.append(c and self._t[i] >= stage_t - 1e-9)
        self.ground_contact, self.maybe_landed = out[0], out[1]
        if out[2]:
            self.landed = True
        return self.landed
