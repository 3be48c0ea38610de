"""The paper's adaptive backstepping altitude law (MODEL.md item 11), in the up axis.

Plant: hddot = f_z(x) + b_z(x) * theta1 * u1 with f_z = -g - (k_t/m) hdot,
b_z = cos(phi) cos(theta) / m, u1 the commanded collective [N] and theta1 the unknown
lumped collective effectiveness (1 healthy; e.g. 0.75 when every lambda_i = 0.75).

    e1 = h - h_d,   e2 = hdot - hdot_d + c1 e1
    u1 = -(e1 + f_z + c1 (hdot - hdot_d) + c2 e2 - hddot_d) / (b_z theta1_hat)
    theta1_hat_dot = rho e2 b_z u1,   projected onto [theta_min, theta_max]

which gives Vdot = -c1 e1^2 - c2 e2^2 <= 0 for V = (e1^2 + e2^2)/2 + theta_tilde^2/(2 rho).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class AdaptiveGains:
    """Gains and projection bounds of the law (CTL_ALT_*), built from the parameters by
    `sitl.control.controller`."""
    c1: float          # [1/s] gain on e1
    c2: float          # [1/s] gain on e2
    rho: float         # [s/m^2] adaptation rate of theta1_hat
    theta_min: float   # [1] projection bounds of theta1_hat
    theta_max: float


class AdaptiveAltitude:
    """The law for mass m [kg], gravity g [m/s^2] and translational drag k_t [N s/m];
    gains are a required `AdaptiveGains` (no built-in numbers)."""

    def __init__(self, m: float, g: float, k_t: float, gains: AdaptiveGains) -> None:
        self.m, self.g, self.k_t = m, g, k_t
        self.reset()
        self.set_gains(gains)

    def set_gains(self, gains: AdaptiveGains) -> None:
        """New gains; theta1_hat is kept, moved inside the new bounds."""
        self.gains = gains
        self.c1, self.c2, self.rho = gains.c1, gains.c2, gains.rho
        self.theta_min, self.theta_max = gains.theta_min, gains.theta_max
        self.theta_hat = min(max(self.theta_hat, self.theta_min), self.theta_max)

    def reset(self) -> None:
        self.theta_hat = 1.0     # start from the healthy vehicle
        self.e1 = self.e2 = 0.0

    def update(self, h, hdot, h_d, hdot_d, hddot_d, cos_tilt, u_min, u_max, dt, adapt):
        """h, hdot: height [m] and climb rate [m/s] (up); h_d, hdot_d, hddot_d: reference
        (h_d NaN: hold the current height, hdot_d NaN: no rate reference); cos_tilt = R33;
        u_min/u_max: collective limits [N]. Returns u1 [N]; adapts theta1_hat if ``adapt``
        and u1 is not saturated (so the estimate does not wind up)."""
        if math.isnan(hdot_d):
            hdot_d = hdot if math.isnan(h_d) else 0.0
        if math.isnan(h_d):
            h_d = h
        c1, c2 = self.c1, self.c2
        e1 = h - h_d
        e2 = hdot - hdot_d + c1 * e1
        b_z = (cos_tilt if cos_tilt > 0.2 else 0.2) / self.m
        f_z = -self.g - self.k_t / self.m * hdot
        th = self.theta_hat
        u1 = -(e1 + f_z + c1 * (hdot - hdot_d) + c2 * e2 - hddot_d) / (b_z * th)
        sat = u1 < u_min or u1 > u_max
        u1 = u_min if u1 < u_min else (u_max if u1 > u_max else u1)
        if adapt and not sat:
            th += self.rho * e2 * b_z * u1 * dt
            th = self.theta_min if th < self.theta_min else (self.theta_max if th > self.theta_max else th)
            self.theta_hat = th
        self.e1, self.e2 = e1, e2
        return u1
