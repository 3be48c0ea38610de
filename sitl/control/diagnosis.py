"""Online motor diagnosis (issue 14): an estimate lam_hat_i of each motor's effectiveness
(f_actual = lambda_i f_cmd, MODEL.md item 9) from what the vehicle observes -- the thrusts
it commanded and the IMU samples of the sensor layer -- never the applied Lambda or the
truth state; and isolation: a motor is *degraded* while its lam_hat is confidently below
the threshold FD_LAM_THR. docs/diagnosis.md explains the choices and the tuning.

The model is linear in Lambda. Over a window [t0, t1] of T = WINDOW_S the rigid-body moment
balance (FRD, principal axes, CG at the body origin) integrates to

    J (w1 - w0) + k_r int(w) + int(w x J w) = sum_i b_i lambda_i F_i,  F_i = int f_hat_i

(b_i: FRD moment per newton of rotor i, the mixer's rows; f_hat_i: the thrust rotor i would
give healthy -- the window-mean command through the nominal rotor lag, first order on rotor
speed, thrust ~ speed^2, in closed form), and the accelerometer at t1 gives the collective,
-m a_z = sum_i lambda_i f_hat_i(t1). Four equations y = [1; b] diag(F) lambda per window;
[1; b] is the mixer B (invertible), so each window gives every rotor's thrust impulse
z_i = lambda_i F_i directly, i.e. a scalar measurement z_i / F_i of lambda_i with a
variance from the IMU noise (sensors: config) and a relative model-error floor (EPS_*).
Each lambda_i then has a scalar Kalman filter with a random-walk model (FD_EST_Q): recursive
least squares with a forgetting set by the process noise. The integral form is what makes
the noisy gyro usable: rates are never differentiated, so gyro white noise enters as
sqrt(2) sigma_g J per window whatever T, and a gyro bias cancels.

A fault is a step, not a random walk: when a window's normalised innovation (sum over the
four rotors) exceeds FD_EST_GATE the variances of the rotors carrying at least RESET_SHARE
of it are re-opened (+ P_RESET), so that one window re-estimates their lambda (a loss is
named in the first window after it) and the others are not dragged along. A window is
closed early (every 4th step from the 8th) when the roll/pitch command differentials have
stepped by JUMP_N since it began: the rate loop reacting to a lost rotor.

The estimate is held (`held` True, `hold_reason` says why) on the ground, with too little
thrust, while the rotor-loss controller spins the vehicle (its dynamics are outside this
model), and on a NaN/inf IMU sample; lam_hat never becomes NaN.

Cost: `Diagnosis.tick` appends the command (every physics step); once per window the IMU
is sampled (`Sensors.imu()`, the sensor layer's public sample) and the filter runs.
"""
from __future__ import annotations

import math

from sitl.api import MotorDiagnosis, Severity

WINDOW_S = 0.02     # [s] estimation window (50 Hz filter updates)
P_INIT = 0.01       # [1] initial variance of lam_hat (sigma 0.1)
P_RESET = 0.04      # [1] variance added when a window's innovation is beyond the gate
RESET_SHARE = 0.1   # [1] a rotor is re-opened if it has this share of the window's NIS
P_MIN = 1e-6        # [1] floor of the variances (keeps the filter responsive)
EPS_M = 0.02        # [1] model-error floor of the moment rows, relative to the row signal
EPS_F = 0.02        # [1] ... of the collective row (drag k_t w_B is not observed)
JUMP_N = 0.15       # [N] change of |f1 - f3| + |f2 - f4| within a window that closes it
JUMP_MIN_S = 0.008  # [s] a window is closed early no sooner than this after it began ...
JUMP_EVERY_S = 0.004  # [s] ... checked this often (times, so any physics rate names a loss
                      # as soon after it as 1 kHz does)
F_EXCITE = 0.3      # [1] below this fraction of m g predicted collective: hold
LAM_HI = 1.5        # [1] lam_hat is kept in [0, LAM_HI]

_isfinite = math.isfinite
_HEALTHY = [False, False, False, False]


class EstimatorGains:
    """FD_* parameters as the estimator uses them (see sitl/paramdefs/diagnosis.py)."""
    __slots__ = ("q", "gate", "thr", "hyst", "conf", "marg")

    def __init__(self, q: float = 0.01, gate: float = 30.0, thr: float = 0.9,
                 hyst: float = 0.03, conf: float = 3.0, marg: float = 0.05) -> None:
        self.marg = marg    # [1] mode 3: rotor-loss law below the hover-with-yaw bound - this
        self.q = q          # [1/s] random-walk intensity of lambda (variance per second)
        self.gate = gate    # [1] normalised-innovation gate of one window (4 rows)
        self.thr = thr      # [1] degraded below this
        self.hyst = hyst    # [1] healthy again above thr + hyst
        self.conf = conf    # [1] "confidently": by this many sigma


def gains_from(p) -> EstimatorGains:
    """FD_* of a ParamStore-like mapping -> `EstimatorGains`."""
    return EstimatorGains(q=p["FD_EST_Q"], gate=p["FD_EST_GATE"], thr=p["FD_LAM_THR"],
                          hyst=p["FD_LAM_HYST"], conf=p["FD_LAM_CONF"],
                          marg=p["FD_FTC_MARG"])


class MotorEstimator:
    """lam_hat for one airframe. af: `sitl.model.airframe.Airframe`; mixer: its `Mixer`
    (FLU rows); dt: physics step [s]; imu: the sensor layer's IMU sample function
    (`Sensors.imu`, returning (t_us, accel_frd [m/s^2], gyro_frd [rad/s], ...));
    gains: `EstimatorGains`.

    Call `tick(f_cmd, in_air)` once per physics step after the model step; it returns None,
    or on the window where isolation changes, the list of (motor 1..4, degraded, lam_hat)."""

    def __init__(self, af, mixer, dt: float, imu, gains: EstimatorGains) -> None:
        self.m, self.g = af.m, af.g
        I = af.inertia
        self.J = (I[0][0], I[1][1], I[2][2])
        self.k_r = af.k_r
        self.tau = af.tau_motor if af.rotor_model else 0.0
        B = mixer.B       # FLU rows; FRD moments: roll same, pitch and yaw negated
        self.b = tuple((B[1][i], -B[2][i], -B[3][i]) for i in range(4))
        # motor i's impulse from (collective, FRD x, y, z moment impulses): B^-1, FRD
        # |b| per axis: the size of a moment row's signal is sum_i |b_i| F_i
        self._babs = tuple(tuple(abs(self.b[i][ax]) for i in range(4)) for ax in range(3))
        Bi = mixer.B_inv
        self._Ainv = tuple((Bi[i][0], Bi[i][1], -Bi[i][2], -Bi[i][3]) for i in range(4))
        self.n = max(1, int(round(WINDOW_S / dt)))
        self.dt = dt
        self.T = self.n * dt      # [s] a full window (one closed early is shorter)
        # rotor-lag decay over a window of k steps, k = 0..n
        self._rho = tuple(math.exp(-k * dt / self.tau) if self.tau > 0.0 else 0.0
                          for k in range(self.n + 1))
        self._imu = imu
        self.gains = gains
        self.lam = [1.0, 1.0, 1.0, 1.0]
        self.P = [P_INIT] * 4     # [1] variance of each lam_hat_i
        self.degraded = [False, False, False, False]
        self.held = True
        self.hold_reason = "on the ground"
        self.suspended = False    # set by the rotor-loss controller while it spins
        # [1] hover with yaw held needs every lambda_i >= m g / (4 f_max) (MODEL.md check 10)
        self.lam_yaw = af.m * af.g / (4.0 * af.f_max)
        self.nis = 0.0            # [1] normalised innovation of the last window
        self.resets = 0           # covariance inflations so far
        self._buf: list = []
        self._s = [0.0, 0.0, 0.0, 0.0]      # sqrt of the predicted thrust [sqrt(N)]
        self._w0 = None                      # gyro at the last window end [rad/s] FRD
        self.reset()

    def reset(self) -> None:
        """Forget: lam_hat 1, sigma sqrt(P_INIT), nothing degraded (a new flight: done on
        the ground once the motors are stopped)."""
        self.lam[:] = [1.0, 1.0, 1.0, 1.0]
        self.degraded[:] = [False, False, False, False]
        self.P[:] = [P_INIT] * 4
        self._w0 = None
        self._buf.clear()

    # --- read-outs ----------------------------------------------------------------------
    def sigma(self) -> tuple[float, float, float, float]:
        P = self.P
        return (math.sqrt(P[0]), math.sqrt(P[1]), math.sqrt(P[2]), math.sqrt(P[3]))

    def diagnosis(self) -> MotorDiagnosis:
        """The published record (sitl.api.MotorDiagnosis)."""
        return MotorDiagnosis(tuple(self.lam), self.sigma(), tuple(self.degraded), self.held)

    def lost_motor(self) -> int:
        """Mode 3's verdict: the motor (1..4) whose lam_hat is confidently below the
        hover-with-yaw bound less FD_FTC_MARG (the lowest such), or 0."""
        g, P, lam = self.gains, self.P, self.lam
        lim = self.lam_yaw - g.marg
        worst, motor = lim, 0
        for i in range(4):
            li = lam[i]
            if li + g.conf * math.sqrt(P[i]) < lim and li < worst:
                worst, motor = li, i + 1
        return motor

    # --- the tick -----------------------------------------------------------------------
    def tick(self, f_cmd, in_air: bool):
        """f_cmd: (f1..f4) [N] commanded on the step just taken; in_air: the commander's
        land detector. Returns None or the isolation changes of this window."""
        buf = self._buf
        buf.append(f_cmd)
        if len(buf) < self.n:
            return None
        return self.window(buf, in_air)

    def _predict_thrust(self, buf):
        """Window-mean command through the rotor lag (first order on rotor speed, thrust
        ~ speed^2), closed form over T: (F_i [N s], f_hat_i(t1) [N])."""
        n = len(buf)
        self._T_last = n * self.dt
        c = [sum(col) / n for col in zip(*buf)]
        last = buf[-1]
        buf.clear()
        T, tau, rho, s = n * self.dt, self.tau, self._rho[n], self._s
        F, fe = [0.0] * 4, [0.0] * 4
        for i in range(4):
            ci = c[i]
            if not _isfinite(ci) or ci < 0.0:
                ci = 0.0       # the model clamps the command the same way
            if tau <= 0.0:
                li = last[i]
                F[i], fe[i] = ci * T, (li if _isfinite(li) and li > 0.0 else 0.0)
                continue
            sc = math.sqrt(ci)
            d0 = s[i] - sc
            F[i] = (sc * sc * T + 2.0 * sc * d0 * tau * (1.0 - rho)
                    + d0 * d0 * 0.5 * tau * (1.0 - rho * rho))
            s1 = sc + d0 * rho
            s[i] = s1
            fe[i] = s1 * s1
        return F, fe

    def _hold(self, why: str) -> None:
        self.held, self.hold_reason = True, why
        self._w0 = None

    def window(self, buf, in_air: bool):
        """One estimation window: buf, the commands of its steps (emptied here)."""
        F, fe = self._predict_thrust(buf)
        if self.suspended:
            return self._hold("rotor-loss controller")
        if not in_air:
            if F[0] + F[1] + F[2] + F[3] < 1e-6 and self.degraded != _HEALTHY:
                self.reset()      # motors stopped (disarmed): the next flight starts afresh
            return self._hold("on the ground")
        sample = self._imu()
        acc, gyr = sample[1], sample[2]
        p1, q1, r1 = gyr
        az = acc[2]
        if not (_isfinite(p1) and _isfinite(q1) and _isfinite(r1) and _isfinite(az)):
            return self._hold("bad IMU sample")      # the next window starts afresh
        w0 = self._w0
        self._w0 = (p1, q1, r1)
        if w0 is None:
            self.held, self.hold_reason = True, "starting"
            return None
        T = self._T_last
        F0, F1, F2, F3 = F
        if F0 + F1 + F2 + F3 < F_EXCITE * self.m * self.g * T:
            self.held, self.hold_reason = True, "low thrust"
            return None
        self.held, self.hold_reason = False, ""
        p0, q0, r0 = w0
        (Jx, Jy, Jz), kr = self.J, self.k_r
        pm, qm, rm = 0.5 * (p0 + p1), 0.5 * (q0 + q1), 0.5 * (r0 + r1)
        # the window's moment impulses (FRD) [N m s] and collective impulse [N s]
        yx = Jx * (p1 - p0) + (kr * pm + (Jz - Jy) * qm * rm) * T
        yy = Jy * (q1 - q0) + (kr * qm + (Jx - Jz) * rm * pm) * T
        yz = Jz * (r1 - r0) + (kr * rm + (Jy - Jx) * pm * qm) * T
        lam = self.lam
        # accelerometer at t1, moved onto the window's mean thrust with the prior lam_hat
        # (second order in the error): -m a_z T - sum (fe_i T - F_i) lam_i ~ sum F_i lam_i
        yc = -self.m * az * T - ((fe[0] * T - F0) * lam[0] + (fe[1] * T - F1) * lam[1]
                                 + (fe[2] * T - F2) * lam[2] + (fe[3] * T - F3) * lam[3])
        # y = A diag(F) lam with A = [1; b] invertible: solve for each rotor's impulse
        # z_i = lam_i F_i, then lam_i is a scalar measurement z_i / F_i
        sig_c = F0 + F1 + F2 + F3
        rs = self._r_sens
        em = EPS_M * EPS_M
        Rc = (EPS_F * sig_c) ** 2 + rs[3] * T * T
        (bx0, bx1, bx2, bx3), (by0, by1, by2, by3), (bz0, bz1, bz2, bz3) = self._babs
        sx = bx0 * F0 + bx1 * F1 + bx2 * F2 + bx3 * F3
        sy = by0 * F0 + by1 * F1 + by2 * F2 + by3 * F3
        sz = bz0 * F0 + bz1 * F1 + bz2 * F2 + bz3 * F3
        Rx = em * sx * sx + rs[0]
        Ry = em * sy * sy + rs[1]
        Rz = em * sz * sz + rs[2]
        P, g = self.P, self.gains
        qT = g.q * T
        nis = 0.0
        meas = []
        for i in range(4):
            a0, ax, ay, az_ = self._Ainv[i]
            Fi = F[i]
            if Fi <= 1e-9:
                meas.append(None)
                continue
            zi = a0 * yc + ax * yx + ay * yy + az_ * yz
            ri = (a0 * a0 * Rc + ax * ax * Rx + ay * ay * Ry + az_ * az_ * Rz) / (Fi * Fi)
            P[i] += qT
            e = zi / Fi - lam[i]
            ni = e * e / (P[i] + ri)
            nis += ni
            meas.append((e, ri, ni))
        self.nis = nis
        reset = nis > g.gate
        if reset:
            self.resets += 1
        for i in range(4):
            m = meas[i]
            if m is None:
                continue
            e, ri, ni = m
            # re-open only the rotors that carry the surprise (isolation: a step on one
            # motor must not drag the estimates of the others)
            Pi = P[i] + P_RESET if reset and ni > RESET_SHARE * nis else P[i]
            k = Pi / (Pi + ri)
            li = lam[i] + k * e
            lam[i] = 0.0 if li < 0.0 else (LAM_HI if li > LAM_HI else li)
            Pi *= 1.0 - k
            P[i] = P_MIN if Pi < P_MIN else Pi
        return self._isolate()

    def set_noise(self, gyro_sd: float, accel_sd: float) -> None:
        """The IMU's configured white noise [rad/s], [m/s^2] (the filter's R): the gyro
        enters the moment rows as J (w1 - w0) (two samples), the accelerometer the
        collective row as m a_z."""
        J = self.J
        self._r_sens = (2.0 * (gyro_sd * J[0]) ** 2, 2.0 * (gyro_sd * J[1]) ** 2,
                        2.0 * (gyro_sd * J[2]) ** 2, (accel_sd * self.m) ** 2 + 1e-8)

    _r_sens = (1e-12, 1e-12, 1e-12, 1e-8)

    def _isolate(self):
        g = self.gains
        changes = None
        P, lam, deg = self.P, self.lam, self.degraded
        for i in range(4):
            k = g.conf * math.sqrt(P[i])
            li = lam[i]
            if not deg[i] and li + k < g.thr:
                deg[i] = True
            elif deg[i] and li - k > g.thr + g.hyst:
                deg[i] = False
            else:
                continue
            if changes is None:
                changes = []
            changes.append((i + 1, deg[i], li))
        return changes


class Diagnosis:
    """The vehicle's diagnosis part: the estimator, its FD_* parameters and the events.
    sensors: the vehicle's `Sensors` (its public ``imu()`` sample); sensor_sec: the
    ``sensors:`` config section (the configured noise is the filter's R); emit: the
    vehicle's event function ``emit(severity, text, kind, **data)``."""

    def __init__(self, af, mixer, dt: float, sensors, sensor_sec: dict, params, emit) -> None:
        self.est = MotorEstimator(af, mixer, dt, sensors.imu, gains_from(params))
        # the white noise of one IMU sample (the vehicle's `sitl.sensors.models`)
        self.est.set_noise(sensors.models.gyro_sd, sensors.models.accel_sd)
        self._buf = self.est._buf
        self._n = self.est.n
        self._jump_min = max(1, round(JUMP_MIN_S / dt))      # [steps]
        self._jump_every = max(1, round(JUMP_EVERY_S / dt))  # [steps]
        self._ac = self._bd = 0.0    # [N] f1 - f3, f2 - f4 at the start of the window
        self.early = 0               # windows closed early
        self.params = params
        self.alloc = None     # CTL_FTC_MODE 3's LamAllocator, set by the Controller
        self.enabled = params["FD_EST_EN"] == 1
        self._emit = emit
        self._notify = lambda: None     # the Controller re-reads its mode on FD_EST_EN
        params.subscribe(self._on_param)

    def _on_param(self, name: str, value) -> None:
        if name.startswith("FD_"):
            self.est.gains = gains_from(self.params)
            was, self.enabled = self.enabled, self.params["FD_EST_EN"] == 1
            if was != self.enabled:
                self.est.reset()
                self._notify()

    def tick(self, f_cmd, in_air: bool) -> None:
        """Every physics step: f_cmd [N] commanded on the step just taken; in_air: the
        commander's land detector. One call and an append per step; the filter runs
        once per window."""
        buf = self._buf
        buf.append(f_cmd)
        n = len(buf)
        if n < self._n:
            if n < self._jump_min or n % self._jump_every:
                return
            # every 4 ms from the 8th: a step in the roll/pitch command differentials since
            # the window began (the rate loop reacting to a lost rotor within a step) closes
            # the window now, so a loss is named in 8-12 ms rather than up to a window
            a, b, c, d = f_cmd
            if abs(a - c - self._ac) + abs(b - d - self._bd) < JUMP_N:
                return
            self.early += 1
        a, b, c, d = f_cmd
        self._ac, self._bd = a - c, b - d
        if not self.enabled:
            buf.clear()
            return
        changes = self.est.window(buf, in_air)
        if changes:
            for motor, degraded, lam in changes:
                text = (f"motor {motor} degraded: lambda {lam:.2f}" if degraded
                        else f"motor {motor} healthy: lambda {lam:.2f}")
                self._emit(Severity.WARNING if degraded else Severity.INFO, text, "diagnosis",
                           motor=motor, degraded=degraded, lam_hat=round(lam, 4))

    def diagnosis(self):
        """sitl.api.MotorDiagnosis, or None while FD_EST_EN is 0."""
        return self.est.diagnosis() if self.enabled else None
