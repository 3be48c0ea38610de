"""The paper's simplified model (eq. 52, completed with x_ddot and q_dot) behind the same
API as the full model: `SimplifiedQuadrotor` is a `Quadrotor` whose state is inertial
position and velocity (N-W-Up), Euler angles (R = Rz Ry Rx) and body rates (F-L-U).
Its equations and RK4 step come from `sitl.model.dynamics.simplified_equations`, like the
full model's; only the state layout and its read-outs differ.

It assumes r_g = 0 and a diagonal inertia (the airframe's other entries are ignored), and
the Euler kinematics are singular at theta = +-pi/2, as in the paper.
"""
from __future__ import annotations

import math

from sitl.model.dynamics import SIMPLE_STATE, simplified_equations
from sitl.model.physics import Quadrotor, euler_to_quat, quat_to_rotation, rotation_to_euler

_PI = math.pi
_NAN = math.nan


def _wrap(a: float) -> float:
    """Angle to [-pi, pi)."""
    return (a + _PI) % (2.0 * _PI) - _PI


def _to_body(rot, x: float, y: float, z: float):
    """R^T (x, y, z): an N-W-Up vector in body F-L-U axes."""
    (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = rot
    return (r11 * x + r21 * y + r31 * z, r12 * x + r22 * y + r32 * z,
            r13 * x + r23 * y + r33 * z)


class SimplifiedQuadrotor(Quadrotor):
    """Quadrotor integrating eq. 52 (state `sitl.model.dynamics.SIMPLE_STATE`)."""

    STATE = SIMPLE_STATE
    equations = staticmethod(simplified_equations)

    def _set_ground(self, x: float, y: float, psi: float) -> None:
        self._s = (x, y, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, _wrap(psi), 0.0, 0.0, 0.0)

    def _set_rigid(self, pos, quat, v_b, omega_b) -> None:
        """Attitude and velocity are converted to Euler angles and inertial velocity."""
        rot = quat_to_rotation(*quat)
        phi, theta, psi = rotation_to_euler(rot)
        u, v, w = v_b
        vi = tuple(row[0] * u + row[1] * v + row[2] * w for row in rot)
        self._s = (*pos, *vi, phi, theta, psi, *omega_b)

    # --- read-outs ----------------------------------------------------------------------
    def snapshot(self):
        """The pose tuple's three entries that are no part of the pose are NaN here (the
        velocity is s[3:6], `v_nwu_of`): a body velocity computed on every tick for no
        reader would add ~9 k instructions (~7 %) to this model's tick."""
        x, y, z, _, _, _, phi, theta, psi, p, q, r = s = self._s
        qw, qx, qy, qz = euler_to_quat(phi, theta, psi)
        return s, (x, y, z, qw, qx, qy, qz, _NAN, _NAN, _NAN, p, q, r)

    @staticmethod
    def v_nwu_of(s):
        return s[3:6]

    def specific_force_of(self, s, f_actual, on_ground: bool):
        rot = quat_to_rotation(*euler_to_quat(*s[6:9]))
        (_, _, _), (_, _, _), (r31, r32, r33) = rot
        g = self.g
        if on_ground:
            return (g * r31, g * r32, g * r33)
        wnd = self.wind_nwu
        k = (self._deriv(*s, *self._prop(*f_actual)) if wnd is None
             else self._windy[2](*s, *self._prop(*f_actual), *wnd))
        ax, ay, az = _to_body(rot, *k[3:6])
        return (ax + g * r31, ay + g * r32, az + g * r33)

    @property
    def euler(self):
        return self._s[6:9]

    @property
    def omega_b(self):
        return self._s[9:12]

    @property
    def quat(self):
        return euler_to_quat(*self._s[6:9])

    @property
    def v_b(self):
        return _to_body(self.rotation, *self._s[3:6])
