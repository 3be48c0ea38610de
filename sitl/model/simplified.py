"""The paper's simplified model (eq. 52, completed with x_ddot and q_dot) behind the same
API as the full model: `SimplifiedQuadrotor` is a `Quadrotor` whose state is inertial
position and velocity (N-W-Up), Euler angles (R = Rz Ry Rx) and body rates (F-L-U).

It assumes r_g = 0 and a diagonal inertia (the airframe's other entries are ignored), and
the Euler kinematics are singular at theta = +-pi/2, as in the paper.
"""
from __future__ import annotations

import math

from sitl.model import rk4
from sitl.model.dynamics import make_simplified_deriv
from sitl.model.physics import Quadrotor, euler_to_quat, quat_to_rotation, rotation_to_euler

_PI = math.pi


def _wrap(a: float) -> float:
    """Angle to [-pi, pi)."""
    return (a + _PI) % (2.0 * _PI) - _PI


class SimplifiedQuadrotor(Quadrotor):
    """Quadrotor integrating eq. 52 (state `sitl.model.dynamics.SIMPLE_STATE`)."""

    def _make_derivs(self) -> None:
        af = self.af
        self._deriv = make_simplified_deriv(af)
        self._gstep = rk4.make_generic_step(self._deriv, af.l, af.d, 12)
        self._step_rotor = self._rotor_step

    def _rotor_step(self, s, dt, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4):
        """`Quadrotor._step_rotor` for this state (psi wrapped to [-pi, pi))."""
        s, sp = self._gstep(s, dt, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4)
        return s[:8] + (_wrap(s[8]),) + s[9:], sp

    def _integrate_direct(self, dt, f1, f2, f3, f4) -> None:
        s, _ = self._gstep(self._s, dt, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                           f1, f2, f3, f4)
        self._s = s[:8] + (_wrap(s[8]),) + s[9:]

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
    @property
    def pos_nwu(self):
        return self._s[0:3]

    @property
    def v_nwu(self):
        return self._s[3:6]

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
    def rotation(self):
        return quat_to_rotation(*self.quat)

    @property
    def v_b(self):
        (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = self.rotation
        x, y, z = self._s[3:6]
        return (r11 * x + r21 * y + r31 * z, r12 * x + r22 * y + r32 * z,
                r13 * x + r23 * y + r33 * z)

    def _accel_inertial_b(self):
        k = self._deriv(*self._s, *self._propulsion())
        (r11, r12, r13), (r21, r22, r23), (r31, r32, r33) = self.rotation
        x, y, z = k[3:6]
        return (r11 * x + r21 * y + r31 * z, r12 * x + r22 * y + r32 * z,
                r13 * x + r23 * y + r33 * z)

    def readout(self):
        return (self.pos_nwu, self.v_nwu, self.quat, self.omega_b, self.specific_force_b)

    def derivative(self):
        """Rates of `SIMPLE_STATE` at the current state and rotor thrusts (no ground)."""
        return self._deriv(*self._s, *self._propulsion())
