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


class AdaptiveAltitude:
    def __init__(self, m: float, g: float, k_t: float = 0.0) -> None:
        self.m, self.g, self.k_t = m, g, k_t
        self.c1, self.c2, self.rho = 2.0, 3.0, 0.05
        self.theta_min, self.theta_max = 0.3, 1.5
        self.reset()

    def configure(self, params) -> None:
        self.c1 = params["CTL_ALT_C1"]
        self.c2 = params["CTL_ALT_C2"]
        self.rho = params["CTL_ALT_RHO"]
        self.theta_min = params["CTL_ALT_TH_MIN"]
        self.theta_max = params["CTL_ALT_TH_MAX"]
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
