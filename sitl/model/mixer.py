"""Control allocation: u = B f (eq. 53/54) and f = B^-1 u, built from the one motor table.

Frames: body F-L-U. u = (u_f [N] total thrust, tau_p, tau_q, tau_r [N m] about x_B, y_B,
z_B); f = (f1, f2, f3, f4) [N], motor i = lambda_i = output channel i.
"""
from __future__ import annotations

from sitl.model.airframe import Airframe, b_matrix


class Mixer:
    """B of MODEL.md for arm length l [m] and yaw-torque ratio d [m]:
    ``B = [[1,1,1,1],[0,-l,0,l],[-l,0,l,0],[d,-d,d,-d]]`` (det 8 d l^2)."""

    def __init__(self, l: float, d: float):
        if not (l > 0.0 and d > 0.0):
            raise ValueError(f"arm length l={l!r} and d={d!r} must be positive")
        self.l, self.d = float(l), float(d)
        # Column i: thrust, then the moment of a unit thrust of motor i, d_i x e_z
        # = (y_i, -x_i, 0) * l, plus its drag torque s_i d (the motor table).
        self.B = b_matrix(self.l, self.d)
        # The rows of B are orthogonal for the "+" frame, so B^-1 = B^T diag(1 / |row|^2).
        norms = [sum(c * c for c in row) for row in self.B]
        for i in range(4):
            for j in range(i + 1, 4):
                if abs(sum(a * b for a, b in zip(self.B[i], self.B[j]))) > 1e-12 * norms[i]:
                    raise ValueError("motor table rows not orthogonal: B^-1 needs a solve")
        self.B_inv = tuple(tuple(self.B[j][i] / norms[j] for j in range(4)) for i in range(4))
        (self._a1, self._b1, self._c1, self._d1), (self._a2, self._b2, self._c2, self._d2), \
            (self._a3, self._b3, self._c3, self._d3), (self._a4, self._b4, self._c4, self._d4) = \
            self.B_inv

    @classmethod
    def from_airframe(cls, af: Airframe) -> "Mixer":
        """The mixer of an airframe's arm length and yaw-torque ratio."""
        return cls(af.l, af.d)

    def allocate(self, u_f: float, tau_p: float, tau_q: float, tau_r: float):
        """Motor thrusts (f1, f2, f3, f4) [N] = B^-1 u, unsaturated (may be < 0 or > f_max)."""
        return (self._a1 * u_f + self._b1 * tau_p + self._c1 * tau_q + self._d1 * tau_r,
                self._a2 * u_f + self._b2 * tau_p + self._c2 * tau_q + self._d2 * tau_r,
                self._a3 * u_f + self._b3 * tau_p + self._c3 * tau_q + self._d3 * tau_r,
                self._a4 * u_f + self._b4 * tau_p + self._c4 * tau_q + self._d4 * tau_r)

    def forward(self, f1: float, f2: float, f3: float, f4: float):
        """(u_f, tau_p, tau_q, tau_r) = B f: total thrust [N] and F-L-U moments [N m]."""
        f = (f1, f2, f3, f4)
        return tuple(sum(b * x for b, x in zip(row, f)) for row in self.B)

    @staticmethod
    def saturate(f, f_max: float):
        """Clamp each thrust to [0, f_max] [N]."""
        return tuple(0.0 if x < 0.0 else (f_max if x > f_max else x) for x in f)
