"""Rotor-loss fault-tolerant mode (CTL_FTC_MODE = 1): when a rotor is lost the vehicle
gives up yaw, spins, and flies on with the other three (Mueller and D'Andrea, ICRA 2014;
the set-up is `sitl.control.ftc_design`).

Fault detection: with CTL_FTC_MODE = 1 it is PERFECT by assumption (the controller reads
the applied Lambda from the vehicle state and engages as soon as one lambda_i is 0 while it
flies a TRAJECTORY setpoint): this shows what the control law can do, not what detection
allows. With CTL_FTC_MODE = 2 `sitl.control.ftc_detect` decides from the rate response
(a moment residual; tens of milliseconds on noise-free rates). Once engaged the mode stays
engaged until the setpoint is OFF or IDLE (disarmed or landed).

The `Controller` owns the mode: it builds a `RotorLossFTC` while CTL_FTC_MODE is 1 or 2
and calls it from its tick; with CTL_FTC_MODE = 0 the healthy tick never touches it.

Loops (frames NED / FRD, plain floats per tick):
- outer (position-loop rate): position P -> velocity PI -> acceleration -> desired
  thrust direction t (NED unit vector) and magnitude |F| [N]; yaw setpoints are ignored.
- inner (every rate-loop step): e = R^T t in the body; scheduled LQR on
  (p, q, e_x, e_y, lagged tau_x, tau_y) around the relaxed hover at the measured spin
  rate -> roll/pitch torques; collective S = |F| / (-n_z); a 3x3 solve gives the thrusts
  of the remaining rotors (torques first, collective shifted into what is left).
"""
from __future__ import annotations

import math

from sitl.control import setpoint as spk

_isfinite = math.isfinite
# Outer-loop gains, slower than the healthy cascade: the spinning inner loop settles in
# about half a second.
_KP_XY, _KV_XY, _KI_XY, _A_XY_MAX, _V_XY_MAX = 0.5, 1.2, 0.1, 2.0, 2.0
_KP_Z, _KV_Z, _KI_Z, _V_UP_MAX, _V_DN_MAX = 1.0, 3.0, 1.0, 1.5, 1.5
_I_XY_MAX, _I_Z_MAX = 1.0, 3.0       # [m/s^2] integrator limits


class RotorLossFTC:
    """The rotor-loss law for one airframe. `sitl.control.controller.Controller` owns it
    (while CTL_FTC_MODE is 1 or 2) and calls it explicitly each tick: `detect`, then once
    engaged `outer` at the position-loop rate and `inner` at the rate-loop rate.

    af: `sitl.model.airframe.Airframe`; mixer: its `Mixer` (FLU rows); dt, dt_rate,
    dt_outer: physics step, rate-loop and position-loop periods [s]; mode 1 or 2."""

    def __init__(self, af, mixer, dt: float, dt_rate: float, dt_outer: float,
                 mode: int) -> None:
        # numpy only here: the vehicle does not import it unless the mode is on
        from sitl.control import ftc_design as fd
        from sitl.control.ftc_detect import RotorLossDetector
        self._sched = (fd.SCHEDULE_LO, fd.SCHEDULE_HI, fd.SCHEDULE_N)
        a = fd.airframe_from(af, mixer)
        self.m, self.g, self.f_max = a.m, a.g, a.f_max
        self.dt_in = dt_rate
        self.dt_out = dt_outer
        self.tau_m = a.tau_m
        self._B = mixer.B         # FLU rows: realised torques for the rotor-lag states
        self.designs = {i: fd.design(a, i, self.dt_in) for i in (1, 2, 3, 4)}
        self.detector = RotorLossDetector(a, dt)
        self.mode = mode          # 1: the applied Lambda is read, 2: the detector decides
        self.engaged = None       # the Design in use, None when not engaged
        self.spin = 0.0           # [rad/s] last measured spin rate (FRD z)
        self.detected = None      # (motor, t_us) of the last engagement
        self.est = None           # mode 3: the MotorEstimator (sitl.control.diagnosis)

    def set_mode(self, mode: int, est=None) -> None:
        """CTL_FTC_MODE 1, 2 or 3 (est: the `MotorEstimator` whose verdict mode 3 takes);
        a change restarts the detector."""
        self.est = est or self.est
        if mode != self.mode:
            self.mode = mode
            self.detector.reset()

    # --- the tick -----------------------------------------------------------------------
    def detect(self, st, sp) -> int:
        """Not engaged, every step: the motor (1..4) to fly without from this step, or 0.
        A loss is acted on only while flying a TRAJECTORY setpoint in the air."""
        if self.mode >= 2:
            lost = self.detector.update(st.omega_frd, st.f_cmd) if sp.kind else 0
            if self.mode == 3:
                # lam_hat names a loss in 6-14 ms, the moment residual in 2-4 ms: from
                # hover at 10 m the law survives the first and not always the second, so
                # mode 3 takes the residual's verdict too
                lost = lost or self.est.lost_motor()
        else:
            lam = st.lam
            lost = lam.index(0.0) + 1 if 0.0 in lam else 0
        return lost if lost and sp.kind == spk.TRAJECTORY and sp.in_air else 0

    def engage(self, lost: int, st) -> None:
        """Fly without motor ``lost`` (1..4) from this step."""
        self.detected = (lost, st.t_us)
        if self.est is not None:      # the spinning flight is outside the estimator's model
            self.est.suspended = True
        D = self.engaged = self.designs[lost]
        self._rows = D.rows
        lo, hi, n = self._sched
        self._n = n
        self._k_sched = (n - 1) / ((hi - lo) * D.r_bar)
        self._lo = lo * D.r_bar
        (self._m00, self._m01, self._m02), (self._m10, self._m11, self._m12), \
            (self._m20, self._m21, self._m22) = D.M_inv
        # realised torques (FRD) feed the rotor-lag states of the LQR
        B = self._B
        self._bx = tuple(B[1][i] for i in D.motors)
        self._by = tuple(-B[2][i] for i in D.motors)
        self._ta = self._torque(*(st.f_actual[i] for i in D.motors))
        self._ix = self._iy = self._iz = 0.0
        self._t = (0.0, 0.0, -1.0)
        self._fmag = self.m * self.g
        self._s_clamped = 0

    def disengage(self) -> None:
        """Back to the cascade (landed, disarmed, or the mode switched off)."""
        self.engaged = None
        self.detector.reset()
        if self.est is not None:
            self.est.suspended = False

    def _torque(self, f0, f1, f2):
        bx, by = self._bx, self._by
        return (bx[0] * f0 + bx[1] * f1 + bx[2] * f2, by[0] * f0 + by[1] * f1 + by[2] * f2)

    def outer(self, st, sp) -> None:
        """Position/velocity loop (engaged, at the position-loop rate): desired thrust
        direction self._t (NED) and |F| [N]."""
        x, y, z = st.pos_ned
        vx, vy, vz = st.v_ned
        dt = self.dt_out
        vsx = self._vel_sp(sp.x, x, sp.vx, _KP_XY)
        vsy = self._vel_sp(sp.y, y, sp.vy, _KP_XY)
        h = math.hypot(vsx, vsy)
        if h > _V_XY_MAX:
            vsx, vsy = vsx * _V_XY_MAX / h, vsy * _V_XY_MAX / h
        vsz = self._vel_sp(sp.z, z, sp.vz, _KP_Z)
        vsz = -_V_UP_MAX if vsz < -_V_UP_MAX else (_V_DN_MAX if vsz > _V_DN_MAX else vsz)
        ax = _KV_XY * (vsx - vx) + self._ix + (sp.ax if _isfinite(sp.ax) else 0.0)
        ay = _KV_XY * (vsy - vy) + self._iy + (sp.ay if _isfinite(sp.ay) else 0.0)
        az = _KV_Z * (vsz - vz) + self._iz
        h = math.hypot(ax, ay)
        if h > _A_XY_MAX:
            ax, ay = ax * _A_XY_MAX / h, ay * _A_XY_MAX / h
        else:
            self._ix = _clamp(self._ix + _KI_XY * (vsx - vx) * dt, _I_XY_MAX)
            self._iy = _clamp(self._iy + _KI_XY * (vsy - vy) * dt, _I_XY_MAX)
        ez = vsz - vz
        # anti-windup: no integration further into a clamped collective
        if not ((self._s_clamped > 0 and ez < 0.0) or (self._s_clamped < 0 and ez > 0.0)):
            self._iz = _clamp(self._iz + _KI_Z * ez * dt, _I_Z_MAX)
        fx, fy, fz = self.m * ax, self.m * ay, self.m * (az - self.g)
        if fz > -0.2 * self.m * self.g:      # never ask for thrust downwards or sideways
            fz = -0.2 * self.m * self.g
        n = math.sqrt(fx * fx + fy * fy + fz * fz)
        self._t = (fx / n, fy / n, fz / n)
        self._fmag = n

    @staticmethod
    def _vel_sp(pos_sp, pos, vel_sp, kp) -> float:
        """PX4 semantics: position (NaN: not controlled) -> velocity, plus feed-forward."""
        v = vel_sp if _isfinite(vel_sp) else 0.0
        if _isfinite(pos_sp):
            v += kp * (pos_sp - pos)
        return v

    def inner(self, st):
        """Attitude and allocation (engaged, at the rate-loop rate): the motor thrusts
        (f1, f2, f3, f4) [N] and the collective [N] the vehicle is flying with."""
        D = self.engaged
        p, q, r = st.omega_frd
        self.spin = r
        qw, qx, qy, qz = st.q_frd_ned
        t0, t1, t2 = self._t
        # e = R^T t, R: FRD -> NED
        ex = ((1.0 - 2.0 * (qy * qy + qz * qz)) * t0 + 2.0 * (qx * qy + qw * qz) * t1
              + 2.0 * (qx * qz - qw * qy) * t2)
        ey = (2.0 * (qx * qy - qw * qz) * t0 + (1.0 - 2.0 * (qx * qx + qz * qz)) * t1
              + 2.0 * (qy * qz + qw * qx) * t2)
        k = int((r - self._lo) * self._k_sched + 0.5)
        k = 0 if k < 0 else (self._n - 1 if k >= self._n else k)
        (pk, qk, exk, eyk, ezk, txk, tyk, k00, k01, k02, k03, k04, k05,
         k10, k11, k12, k13, k14, k15) = self._rows[k]
        tax, tay = self._ta
        x0, x1, x2, x3, x4, x5 = p - pk, q - qk, ex - exk, ey - eyk, tax - txk, tay - tyk
        tx = txk - (k00 * x0 + k01 * x1 + k02 * x2 + k03 * x3 + k04 * x4 + k05 * x5)
        ty = tyk - (k10 * x0 + k11 * x1 + k12 * x2 + k13 * x3 + k14 * x4 + k15 * x5)
        S = self._fmag / -ezk
        f0, f1, f2 = self._allocate(S, tx, ty)
        ftx, fty = self._torque(f0, f1, f2)
        if self.tau_m > 0.0:
            a = self.dt_in / self.tau_m
            self._ta = (tax + (ftx - tax) * a, tay + (fty - tay) * a)
        else:
            self._ta = (ftx, fty)
        f = [0.0, 0.0, 0.0, 0.0]
        i0, i1, i2 = D.motors
        f[i0], f[i1], f[i2] = f0, f1, f2
        return (f[0], f[1], f[2], f[3]), (S if self._s_clamped <= 0 else min(S, f0 + f1 + f2))

    def _allocate(self, S, tx, ty):
        """Thrusts of the remaining rotors [N] for collective S [N] and FRD torques [N m]:
        the torques are kept, S is moved into the range that keeps every rotor in
        [0, f_max] (self._s_clamped: +1 lowered, -1 raised, 0 as asked)."""
        fm = self.f_max
        m00, m01, m02, m10, m11, m12, m20, m21, m22 = (
            self._m00, self._m01, self._m02, self._m10, self._m11, self._m12,
            self._m20, self._m21, self._m22)
        b0, b1, b2 = m01 * tx + m02 * ty, m11 * tx + m12 * ty, m21 * tx + m22 * ty
        lo, hi = -1e9, 1e9
        for b, c in ((b0, m00), (b1, m10), (b2, m20)):
            if c > 1e-9:
                lo = max(lo, -b / c)
                hi = min(hi, (fm - b) / c)
        self._s_clamped = 0
        if lo <= hi:
            if S > hi:
                S, self._s_clamped = hi, 1
            elif S < lo:
                S, self._s_clamped = lo, -1
        else:
            S, self._s_clamped = 0.5 * (lo + hi), 1
        f0, f1, f2 = b0 + m00 * S, b1 + m10 * S, b2 + m20 * S
        return (fm if f0 > fm else (0.0 if f0 < 0.0 else f0),
                fm if f1 > fm else (0.0 if f1 < 0.0 else f1),
                fm if f2 > fm else (0.0 if f2 < 0.0 else f2))


def _clamp(x: float, lim: float) -> float:
    return lim if x > lim else (-lim if x < -lim else x)
