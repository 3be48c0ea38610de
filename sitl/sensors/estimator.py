"""The onboard estimator (``estimator.source: ekf``): what the controller, the commander
and the state messages fly on instead of the truth. A steady-state-gain filter in plain
floats, run at ``estimator.rate_hz`` on the vehicle's sensors (`sitl.sensors.models`:
the same IMU bias walk, baro drift, GPS fixes and Earth field as the MAVLink sensor
messages), with its own white-noise stream (seeded):

- IMU: gyro and accelerometer: truth + the vehicle's bias + white noise of the configured
  density at the estimator's rate (`ImuFeed`: the sensor's samples averaged over the
  filter interval, as EKF2 takes the IMU down-sampled to 100 Hz);
- attitude: the gyro integrated (quaternion), corrected towards the accelerometer's
  gravity direction and the magnetometer's heading (Mahony's complementary filter, with
  the gyro bias as its integral state);
- position and velocity: the accelerometer rotated to NED and integrated, corrected by the
  GPS (each fix of ``sensors.gps_rate_hz``, ``sensors.gps_latency_s`` late and fused against the
  estimate of that time) and by the barometer's height (its offset tracked against the
  GPS height); without the barometer the GPS height holds the altitude.
- innovation gating as EKF2: a GPS position further than ``gps_gate_m`` from the estimate
  is rejected; rejected for ``RESET_TIMEOUT_S`` (EKF2's reset_timeout_max, 7 s) the
  position resets to the GPS. A failed sensor (`sitl.failures`) is not fused: GPS OFF ->
  dead reckoning; baro OFF -> GPS height; mag OFF -> gyro heading.

The truth stays in `LiveState` (truth CSV, Zenoh pose); `NavState` is a `VehicleState`
(same fields, NED/FRD) whose motors and ground contact are the truth's.
"""
from __future__ import annotations

import math
import random
from collections import deque

from sitl.api import VehicleState
from sitl.model.frames import quat_to_euler
from sitl.sensors import failure_types as fl
from sitl.sensors.models import SensorModels
from sitl.sensors.world import rotate_ned_to_frd

RESET_TIMEOUT_S = 7.0     # [s] EKF2 reset_timeout_max: rejected this long -> reset to GPS
AUX_HZ = 50.0            # [Hz] magnetometer and barometer samples fused
TILT_BASE_S = 1.0        # [s] baseline of the GPS-aided tilt correction
STALE_IMU, STALE_GPS = 20, 3   # equal samples after which a sensor is stale (PX4's
                                # DataValidator: 100 at the sensor rate; mag/baro at 50 Hz)


def _rot(q, v):
    """FRD -> NED: R(q) v for q = (w, x, y, z)."""
    w, x, y, z = q
    a, b, c = v
    return ((1 - 2 * (y * y + z * z)) * a + 2 * (x * y - w * z) * b + 2 * (x * z + w * y) * c,
            2 * (x * y + w * z) * a + (1 - 2 * (x * x + z * z)) * b + 2 * (y * z - w * x) * c,
            2 * (x * z - w * y) * a + 2 * (y * z + w * x) * b + (1 - 2 * (x * x + y * y)) * c)


class ImuFeed:
    """The estimator's IMU samples: truth + the vehicle's IMU bias (random walk,
    `SensorModels`) + white noise of the noise density at the estimator's rate."""

    def __init__(self, rng: random.Random, models, dt: float):
        self._g = rng.gauss
        sq = math.sqrt(1.0 / dt)
        self.gyro_sd = models.gyro_density * sq
        self.accel_sd = models.accel_density * sq
        self._bg, self._ba = models.gyro_bias.at, models.accel_bias.at

    def sample(self, t_s: float, omega, f):
        g, bg, ba = self._g, self._bg(t_s), self._ba(t_s)
        sg, sa = self.gyro_sd, self.accel_sd
        return ((omega[0] + bg[0] + g(0.0, sg), omega[1] + bg[1] + g(0.0, sg),
                 omega[2] + bg[2] + g(0.0, sg)),
                (f[0] + ba[0] + g(0.0, sa), f[1] + ba[1] + g(0.0, sa), f[2] + ba[2] + g(0.0, sa)))


class NavState(VehicleState):
    """The estimate as a `VehicleState`; motors, Lambda and ground contact from the truth.
    `step` (every physics tick) runs the estimator."""

    def __init__(self, truth: VehicleState, home, est: "Estimator"):
        self._truth, self._home, self.step = truth, home, est.step
        self.pos_ned, self.v_ned = truth.pos_ned, truth.v_ned
        self.q_frd_ned, self.omega_frd = truth.q_frd_ned, truth.omega_frd
        self.accel_frd = truth.accel_frd

    t_us = property(lambda s: s._truth.t_us)
    f_cmd = property(lambda s: s._truth.f_cmd)
    f_actual = property(lambda s: s._truth.f_actual)
    lam = property(lambda s: s._truth.lam)
    on_ground = property(lambda s: s._truth.on_ground)
    euler = property(lambda s: quat_to_euler(*s.q_frd_ned))

    @property
    def lat_deg(self):
        return self._home.ned_to_lla(*self.pos_ned)[0]

    @property
    def lon_deg(self):
        return self._home.ned_to_lla(*self.pos_ned)[1]

    @property
    def alt_amsl(self):
        return self._home.alt_amsl - self.pos_ned[2]


class GpsFusion:
    """The estimator's GPS bookkeeping: the fix source (`sitl.sensors.models.GpsFix`), the
    last epoch taken, fixes waiting for their latency, the past estimates they are fused
    against, the velocity history of the tilt correction, the gate's rejection clock."""

    __slots__ = ("fix", "k", "queue", "hist", "lag", "past", "tilt", "tilt_t",
                 "rejected_since", "resets")

    def __init__(self, fix, lag: int):
        self.fix, self.k, self.lag = fix, -1, lag      # lag [estimator steps]
        self.queue: deque = deque()                    # (due t [s], pos, vel)
        self.hist: deque = deque(maxlen=lag + 1)       # past (p, v, cf) estimates
        self.past: deque = deque(maxlen=int(round(TILT_BASE_S * fix.rate_hz)))
        self.tilt = (0.0, 0.0, 0.0)    # [rad/s] body correction, held between fixes
        self.tilt_t = -1e9             # [s] estimator time it was computed
        self.rejected_since: float | None = None       # [s] estimator time
        self.resets = 0


class Estimator:
    """``sec``: the ``estimator:`` config; ``truth``: the vehicle's LiveState; ``failures``:
    its `sitl.failures.Failures`; ``phys_hz``: the physics rate; ``models``: the vehicle's
    `SensorModels` (its sensors' bias, drift, GPS fixes, Earth field). `step` on every
    tick."""

    # gains (class constants: the instance keeps its attributes inline for the tick)
    kp_att, ki_att = 2.0, 0.5           # [1/s], [1/s^2] Mahony, on the ground
    kp_air, ki_air = 0.1, 0.002         # in the air without GPS velocity
    # in the air with GPS: the specific force in NED compared with the GPS velocity's
    # change over TILT_BASE_S (ArduPilot DCM's GPS-aided drift correction: the
    # accelerometer alone mistakes any manoeuvre for a tilt)
    k_tilt, ki_tilt = 0.5, 0.05         # [1/s], [1/s] of the tilt rate
    k_mag = 0.1                         # [1/s] heading correction
    # GPS: position -> p, v [1/s, 1/s^2]; velocity -> v [1/s]. The GPS velocity is 6x
    # more precise than its position over a fix interval: trusted more
    k_pos, k_vel, k_gv = 1.0, 0.5, 1.0
    k_baro, k_bz = 2.0, 0.2             # height [1/s], accel z bias [1/s^2]

    def __init__(self, sec: dict, seed: int, home, truth: VehicleState, failures, phys_hz: int,
                 models=None):
        self._div = max(1, int(round(phys_hz / float(sec.get("rate_hz", 100)))))
        self._cnt = 0
        self.dt = dt = self._div / float(phys_hz)
        self._aux_every = max(1, int(round(1.0 / (AUX_HZ * dt))))   # steps per mag/baro
        rng = random.Random(0x454B46 + int(seed))       # "EKF"
        self._g = rng.gauss
        if models is None:
            models = SensorModels(sec, seed, home)
        self.models = models
        self.imu = ImuFeed(rng, models, dt)
        self._truth, self._fail = truth, failures
        self.nav = NavState(truth, home, self)
        self.q = truth.q_frd_ned
        self.p, self.v = list(truth.pos_ned), list(truth.v_ned)
        self.bg = [0.0, 0.0, 0.0]        # [rad/s] gyro bias estimate
        self.baz = 0.0                   # [m/s^2] vertical accel bias estimate
        self._cf = [0.0, 0.0, 0.0]        # [m/s] specific force NED, integrated
        self.gs = GpsFusion(models.gps, max(0, int(round(models.gps.latency_s / dt))))
        self.gate_m = float(sec.get("gps_gate_m", 5.0))
        # [m] GPS height - baro height, tracked against the GPS; zeroed at boot as PX4 does
        self.baro_off = -models.baro_error(0.0)
        self.t = 0.0
        self._held: dict = {}       # what a STUCK sensor repeats
        self._same: dict = {}       # key -> (last value, how many times repeated)
        self._baro_h = 0.0
        self._aux = 0
        self._mag_rate = 0.0        # [rad/s] heading correction about NED down

    # --- the step ---------------------------------------------------------------------
    def step(self) -> None:
        self._cnt -= 1
        if self._cnt > 0:
            return
        self._cnt = self._div
        st, dt, g = self._truth, self.dt, self._g
        self.t += dt
        fail = self._fail
        t_s = st.t_us * 1e-6
        gyro, f = self.imu.sample(t_s, st.omega_frd, st.accel_frd)
        if fail.active:
            if fail.type_of(fl.GYRO) == fl.OFF:
                gyro = (0.0, 0.0, 0.0)
            if fail.type_of(fl.ACCEL) == fl.OFF:
                f = (0.0, 0.0, 0.0)
        q = self.q
        bg = self.bg
        wx, wy, wz = gyro[0] - bg[0], gyro[1] - bg[1], gyro[2] - bg[2]
        # attitude: the tilt from the gravity direction, heading from the magnetometer.
        # On the ground the accelerometer is gravity alone: fast; in the air it also
        # carries the manoeuvre: the GPS velocity tells which part is tilt (`_tilt`, from
        # `_fuse_gps`); without GPS slow (the gyro holds the attitude, its bias learnt)
        gps_tilt = not st.on_ground and self.t - self.gs.tilt_t < 1.0
        if gps_tilt:
            kp, ki = 1.0, self.ki_tilt
            ex, ey, ez = self.gs.tilt
        else:
            kp, ki = (self.kp_att, self.ki_att) if st.on_ground else (self.kp_air, self.ki_air)
            fn = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
            ex = ey = ez = 0.0
            if 0.5 * 9.81 < fn < 1.5 * 9.81:
                vx, vy, vz = f[0] / fn, f[1] / fn, f[2] / fn
                qw, qx, qy, qz = q      # R^T (0, 0, -1): minus R's third row
                px, py, pz = (2.0 * (qw * qy - qx * qz), -2.0 * (qy * qz + qw * qx),
                              2.0 * (qx * qx + qy * qy) - 1.0)
                ex, ey, ez = vy * pz - vz * py, vz * px - vx * pz, vx * py - vy * px
        self._aux -= 1
        aux = self._aux <= 0
        if aux:
            self._aux = self._aux_every
        mag_ok = aux and (not fail.active or fail.type_of(fl.MAG) != fl.OFF)
        if mag_ok:
            m = rotate_ned_to_frd(st.q_frd_ned, self.models.mag_ned)
            m = (m[0] + g(0.0, self.models.mag_sd), m[1] + g(0.0, self.models.mag_sd),
                 m[2] + g(0.0, self.models.mag_sd))
            if fail.active and fail.type_of(fl.MAG) == fl.STUCK:
                m = self._held.setdefault("mag", m)
            else:
                self._held.pop("mag", None)
            mag_ok = not self._stale("mag", m, STALE_IMU)
        if mag_ok:      # a new heading error, held until the next mag sample
            m = _rot(q, m)
            err = math.atan2(m[1], m[0]) - self.models.declination
            self._mag_rate = -self.k_mag * ((err + math.pi) % (2.0 * math.pi) - math.pi)
        elif aux:
            self._mag_rate = 0.0
        mr = self._mag_rate
        if mr:          # the correction about NED down, in the body: mr * R^T e_z
            qw, qx, qy, qz = q
            cx, cy, cz = (2.0 * mr * (qx * qz - qw * qy), 2.0 * mr * (qy * qz + qw * qx),
                          mr * (1.0 - 2.0 * (qx * qx + qy * qy)))
            ex, ey, ez = ex + cx, ey + cy, ez + cz
        bg[0] -= ki * ex * dt
        bg[1] -= ki * ey * dt
        bg[2] -= ki * ez * dt
        wx, wy, wz = wx + kp * ex, wy + kp * ey, wz + kp * ez
        if mr:         # the heading's own gain (k_mag), not the tilt's
            wx, wy, wz = wx + (1.0 - kp) * cx, wy + (1.0 - kp) * cy, wz + (1.0 - kp) * cz
        w, x, y, z = q
        hd = 0.5 * dt
        w, x, y, z = (w - hd * (x * wx + y * wy + z * wz), x + hd * (w * wx + y * wz - z * wy),
                      y + hd * (w * wy + z * wx - x * wz), z + hd * (w * wz + x * wy - y * wx))
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        self.q = q = (w * n, x * n, y * n, z * n)
        # position and velocity: the accelerometer in NED, plus gravity
        an, ae, ad = _rot(q, f)
        cf = self._cf
        cf[0] += an * dt
        cf[1] += ae * dt
        cf[2] += ad * dt
        ad += 9.81 - self.baz
        p, v = self.p, self.v
        for i, a in enumerate((an, ae, ad)):
            p[i] += dt * (v[i] + 0.5 * a * dt)
            v[i] += dt * a
        self.gs.hist.append((tuple(p), tuple(v), (cf[0], cf[1], cf[2])))
        self._gps_step(st, t_s)
        if aux:
            self._height(st, t_s)
        nav = self.nav
        nav.pos_ned, nav.v_ned, nav.q_frd_ned = tuple(p), tuple(v), q
        nav.omega_frd = (gyro[0] - bg[0], gyro[1] - bg[1], gyro[2] - bg[2])
        nav.accel_frd = f

    def _stale(self, key: str, value, limit: int) -> bool:
        """PX4's data validator: a sensor whose value has not changed for ``limit``
        samples is stale (stuck) and not fused."""
        last, n = self._same.get(key, (None, 0))
        n = n + 1 if value == last else 0
        self._same[key] = (value, n)
        return n >= limit

    def _gps_step(self, st, t_s: float) -> None:
        fail = self._fail
        gtype = fail.type_of(fl.GPS) if fail.active else fl.OK
        k = self.gs.fix.measured(t_s)
        if k > self.gs.k and gtype != fl.OFF:     # a new fix measured (the vehicle's)
            self.gs.k = k
            e = self.gs.fix.fix(k)
            p, v = st.pos_ned, st.v_ned
            pos = [p[0] + e[0], p[1] + e[1], p[2] + e[2]]
            vel = [v[0] + e[3], v[1] + e[4], v[2] + e[5]]
            if gtype == fl.WRONG:
                pos[0] += fail.value_of(fl.GPS)
            if gtype == fl.STUCK:
                pos, vel = self._held.setdefault("gps", (pos, vel))
            else:
                self._held.pop("gps", None)
            if not self._stale("gps", pos, STALE_GPS):
                self.gs.queue.append((self.t + self.gs.lag * self.dt, pos, vel))
        while self.gs.queue and self.gs.queue[0][0] <= self.t + 1e-9:
            _, pos, vel = self.gs.queue.popleft()
            self._fuse_gps(pos, vel)

    def _fuse_gps(self, pos, vel) -> None:
        ph, vh, ch = self.gs.hist[0]    # the estimate when the GPS measured
        self._gps_tilt(vel, ch)
        i = [pos[k] - ph[k] for k in range(3)]
        dt_g = 1.0 / self.gs.fix.rate_hz
        p, v = self.p, self.v
        if math.hypot(i[0], i[1]) > self.gate_m:       # innovation gate
            if self.gs.rejected_since is None:
                self.gs.rejected_since = self.t
            if self.t - self.gs.rejected_since < RESET_TIMEOUT_S:
                for k in (0, 1):    # the velocity has its own gate (EKF2): still fused
                    v[k] += self.k_gv * dt_g * (vel[k] - vh[k])
                return
            p0, v0 = tuple(p), tuple(v)
            for k in (0, 1):                            # reset to the GPS
                p[k] += i[k]
                v[k] = vel[k]
            self.gs.resets += 1
            self.gs.rejected_since = None
            self._shift_history(p0, v0)
            return
        self.gs.rejected_since = None
        p0, v0 = tuple(p), tuple(v)
        for k in (0, 1):
            p[k] += self.k_pos * dt_g * i[k]
            v[k] += self.k_vel * dt_g * i[k] + self.k_gv * dt_g * (vel[k] - vh[k])
        # the GPS height: the baro's offset follows it slowly, or it holds the height
        baro_ok = not self._fail.active or self._fail.type_of(fl.BARO) != fl.OFF
        if baro_ok:
            self.baro_off += 0.02 * dt_g * ((-self._baro_h) - pos[2] - self.baro_off)
        else:
            p[2] += self.k_pos * dt_g * i[2]
            v[2] += self.k_vel * dt_g * i[2] + self.k_gv * dt_g * (vel[2] - vh[2])
            self.baz -= self.k_bz * dt_g * i[2]
        # the stored past estimates move with the correction (the next late GPS compares
        # with what the estimate now says that time was)
        self._shift_history(p0, v0)

    def _gps_tilt(self, vel, cf) -> None:
        """The tilt correction from a GPS velocity ``vel`` [m/s] NED and the integrated
        specific force ``cf`` [m/s] NED at its measurement: over the last TILT_BASE_S,
        the velocity change minus gravity is the true specific force; the rotation that
        takes the measured one onto it is the tilt error (its north and east parts; the
        heading is the magnetometer's)."""
        past = self.gs.past
        tm = self.t - self.gs.lag * self.dt
        if len(past) == past.maxlen:
            pv, pc, pt = past[0]
            T = tm - pt
            if 0.0 < T < 2.0 * TILT_BASE_S:
                fm = ((cf[0] - pc[0]) / T, (cf[1] - pc[1]) / T,
                      (cf[2] - pc[2]) / T - self.baz)
                fg = ((vel[0] - pv[0]) / T, (vel[1] - pv[1]) / T, (vel[2] - pv[2]) / T - 9.81)
                nm = math.sqrt(fm[0] * fm[0] + fm[1] * fm[1] + fm[2] * fm[2])
                ng = math.sqrt(fg[0] * fg[0] + fg[1] * fg[1] + fg[2] * fg[2])
                if nm > 4.0 and ng > 4.0:
                    k = self.k_tilt / (nm * ng)
                    en = k * (fm[1] * fg[2] - fm[2] * fg[1])     # [rad/s] NED
                    ee = k * (fm[2] * fg[0] - fm[0] * fg[2])
                    w, x, y, z = self.q                            # R^T (en, ee, 0)
                    self.gs.tilt = ((1 - 2 * (y * y + z * z)) * en + 2 * (x * y + w * z) * ee,
                                  2 * (x * y - w * z) * en + (1 - 2 * (x * x + z * z)) * ee,
                                  2 * (x * z + w * y) * en + 2 * (y * z - w * x) * ee)
                    self.gs.tilt_t = self.t
        past.append((tuple(vel), cf, tm))

    def _shift_history(self, p0, v0) -> None:
        """Move the stored past estimates by the correction just made (from p0, v0)."""
        p, v = self.p, self.v
        dp = [p[k] - p0[k] for k in range(3)]
        dv = [v[k] - v0[k] for k in range(3)]
        self.gs.hist = deque(((tuple(a + d for a, d in zip(hp, dp)),
                             tuple(a + d for a, d in zip(hv, dv)), hc)
                            for hp, hv, hc in self.gs.hist),
                           maxlen=self.gs.lag + 1)

    def _height(self, st, t_s: float) -> None:
        fail = self._fail
        if fail.active and fail.type_of(fl.BARO) == fl.OFF:
            return
        # baro height above home [m]: truth + the vehicle's baro bias and drift + noise
        h = -st.pos_ned[2] + self.models.baro_error(t_s) + self._g(0.0, self.models.baro_sd)
        if fail.active and fail.type_of(fl.BARO) == fl.STUCK:
            h = self._held.setdefault("baro", h)
        else:
            self._held.pop("baro", None)
        if self._stale("baro", h, STALE_IMU):
            return
        self._baro_h = h
        i = (-h - self.baro_off) - self.p[2]
        dt = self.dt * self._aux_every
        self.p[2] += self.k_baro * dt * i
        self.v[2] += 0.5 * self.k_baro * self.k_baro * dt * i
        self.baz -= self.k_bz * dt * i
