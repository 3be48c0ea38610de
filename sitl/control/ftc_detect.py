"""Rotor-loss detector from the rate response (CTL_FTC_MODE = 2): a residual of the body
moment balance, attributed to one rotor.

Each step the controller knows the thrusts it commanded; with the nominal rotor lag
(first order on rotor speed, thrust ~ speed^2) it predicts the thrusts actually produced,
hence the FRD moments tau_hat. From the measured rates the moment that actually acted is
``J omega_dot + k_r omega + omega x J omega`` (omega_dot by finite difference over one
step). If rotor i lost a fraction (1 - lambda_i) of its thrust, the residual is
``-(1 - lambda_i) b_i f_i`` (b_i: moment per newton of rotor i), so projecting the residual
on b_i f_i estimates mu_i = 1 - lambda_i. A rotor is declared lost when its low-passed
mu_i stays above MU_LOST for HOLD_T: partial losses (lambda 0.7 gives mu 0.3) do not
trigger. Plain floats per tick.
"""
from __future__ import annotations

import math

MU_LOST = 0.8       # [1] estimated thrust loss that declares the rotor lost
HOLD_T = 0.002      # [s] ... held this long
FILTER_T = 0.0      # [s] low-pass time constant of mu
F_MIN = 0.3         # [N] below this predicted thrust a rotor's mu is not estimated


class RotorLossDetector:
    def __init__(self, a, dt: float) -> None:
        """a: `ftc_design.Airframe3` (FRD moment rows a.B[1:4]); dt: step [s]."""
        self.dt = dt
        self.J = a.J
        self.k_r = a.k_r
        self.b = [tuple(float(a.B[row, i]) for row in (1, 2, 3)) for i in range(4)]
        self.rho = math.exp(-dt / a.tau_m) if a.tau_m > 0.0 else 0.0   # rotor speed lag per step
        self.alpha = dt / (FILTER_T + dt)
        self.reset()

    def reset(self) -> None:
        self.s = [0.0, 0.0, 0.0, 0.0]     # sqrt of predicted thrust [sqrt(N)]
        self.mu = [0.0, 0.0, 0.0, 0.0]
        self._t = [0.0, 0.0, 0.0, 0.0]
        self._w = None

    def update(self, omega_frd, f_cmd_prev) -> int:
        """omega_frd [rad/s] now; f_cmd_prev [N]: the thrusts commanded one step ago (they
        acted over that step). Returns the lost motor (1..4) or 0."""
        rho = self.rho
        s = self.s
        f = [0.0] * 4
        for i in range(4):
            c = f_cmd_prev[i]
            c = c ** 0.5 if c > 0.0 else 0.0
            s1 = c + (s[i] - c) * rho
            m = 0.5 * (s[i] + s1)          # mid-step rotor speed (scaled)
            f[i] = m * m
            s[i] = s1
        p, q, r = omega_frd
        w = self._w
        self._w = (p, q, r)
        if w is None:
            return 0
        dt = self.dt
        Jx, Jy, Jz = self.J
        pm, qm, rm = 0.5 * (p + w[0]), 0.5 * (q + w[1]), 0.5 * (r + w[2])
        kr = self.k_r
        # moment that acted, from the rates (Euler's equations, principal axes)
        mx = Jx * (p - w[0]) / dt + kr * pm + (Jz - Jy) * qm * rm
        my = Jy * (q - w[1]) / dt + kr * qm + (Jx - Jz) * rm * pm
        mz = Jz * (r - w[2]) / dt + kr * rm + (Jy - Jx) * pm * qm
        b = self.b
        for i in range(4):
            bx, by, bz = b[i]
            mx -= bx * f[i]
            my -= by * f[i]
            mz -= bz * f[i]
        lost = 0
        a = self.alpha
        for i in range(4):
            fi = f[i]
            mu = 0.0
            if fi > F_MIN:
                bx, by, bz = b[i]
                n2 = (bx * bx + by * by + bz * bz) * fi * fi
                mu = -(mx * bx + my * by + mz * bz) * fi / n2
            self.mu[i] += a * (mu - self.mu[i])
            if self.mu[i] > MU_LOST:
                self._t[i] += dt
                if self._t[i] >= HOLD_T and not lost:
                    lost = i + 1
            else:
                self._t[i] = 0.0
        return lost
