"""The vehicle's own wind estimate, as a multicopter autopilot makes it from the drag
model (PX4's EKF2 multirotor drag fusion, EKF2_DRAG_CTRL / EKF2_MCOEF): with linear drag
-k_t (v - wind) and the thrust along body z, the accelerometer's body x/y specific force is
f = -(k_t/m) (v_b - wind_b) there, so the air-relative velocity in body x/y is -(m/k_t) f;
its body z follows from no vertical wind; wind = v - R v_air. Low-passed (time constant
``TAU_S``, in sim time) and sampled lazily, when the I/O layer asks (WIND_COV), so the tick
never pays for it. Variances: the spread of the raw drag wind about the estimate.
Frames NED [m/s]; reads the vehicle's `VehicleState` (the accelerometer's specific force
and the velocity)."""
from __future__ import annotations

import math

from sitl.model.frames import quat_to_rotation

TAU_S = 2.0          # [s] low-pass time constant of the estimate


class WindEstimator:
    def __init__(self, mass: float, k_t: float, state):
        self._m_kt = mass / k_t if k_t > 0.0 else 0.0
        self._st = state
        self._t_us: int | None = None
        self.wind_ned = (0.0, 0.0, 0.0)     # [m/s]
        self.var_h = self.var_v = 0.0       # [m^2/s^2]

    def _raw(self):
        st = self._st
        f = st.accel_frd
        bx, by = -self._m_kt * f[0], -self._m_kt * f[1]     # air-relative, body x/y
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = quat_to_rotation(*st.q_frd_ned)
        v = st.v_ned
        bz = (v[2] - r20 * bx - r21 * by) / r22 if abs(r22) > 1e-3 else 0.0
        return (v[0] - (r00 * bx + r01 * by + r02 * bz),
                v[1] - (r10 * bx + r11 * by + r12 * bz), 0.0)

    def update(self):
        """(wind_ned [m/s], var_horiz, var_vert [m^2/s^2]) now; in the air only (on the
        ground the thrust carries no drag information: the estimate holds)."""
        st = self._st
        t = st.t_us
        if st.on_ground or self._m_kt == 0.0:
            self._t_us = t
            return self.wind_ned, self.var_h, self.var_v
        raw = self._raw()
        if self._t_us is None:
            a = 1.0
        else:
            a = 1.0 - math.exp(-max(0.0, (t - self._t_us) * 1e-6) / TAU_S)
        self._t_us = t
        e = self.wind_ned
        dn, de = raw[0] - e[0], raw[1] - e[1]
        self.wind_ned = (e[0] + a * dn, e[1] + a * de, 0.0)
        self.var_h += a * (0.5 * (dn * dn + de * de) - self.var_h)
        return self.wind_ned, self.var_h, self.var_v
