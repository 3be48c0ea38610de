"""The vehicle's physical sensors: the slowly varying part of each sensor's error (IMU bias
random walk, barometer drift, the GPS fix noise per epoch, its satellites and dilution),
the Earth's field at home, and the white-noise magnitudes. One `SensorModels` per vehicle,
shared by every reader of a sensor (the MAVLink/ULog samples in `sitl.sensors.suite`, the
onboard estimator, the motor diagnosis): they all see the same bias, drift and GPS fix;
each reader draws only its own white noise.

The slow processes step on fixed sim-time grids (`Drift`), so their value at a time never
depends on when, or how often, anyone reads them: a client asking for HIGHRES_IMU at
200 Hz instead of 50 Hz never changes what the estimator measures (nor the flight).
Reading is lazy and cheap (a compare, and a few draws per grid step that has passed).

Default magnitudes and their sources (`sitl/paramdefs/sensors.py`): IMU noise density of
the TDK ICM-42688-P (Pixhawk 6C / 6X; datasheet: gyro 2.8 mdps/sqrt(Hz), accel
70 ug/sqrt(Hz)); bias random walk of Kalibr's imu.yaml example (ADIS16448 from its
datasheet: a datasheet gives the bias instability, not the walk); barometer noise of the
MS5611 at OSR 4096 (0.012 mbar RMS, ~0.1 m); GPS of a u-blox M8/M9 (5-10 Hz navigation
rate, ~0.1 s latency as EKF2_GPS_DELAY).
"""
from __future__ import annotations

import math
import random
from functools import lru_cache

from sitl.sensors.noise import _vec3

HDOP0, VDOP0 = 0.8, 1.2   # dilution with SATS0 satellites (a clear sky, u-blox M8)
SATS0, SATS_SD, SATS_TAU_S = 13.0, 1.5, 60.0   # satellites used: mean, spread, correlation
SATS_MIN, SATS_MAX = 10, 16
GRID_IMU_S = 0.1          # [s] bias random-walk step
GRID_BARO_S = 1.0         # [s] baro drift step
GRID_SATS_S = 1.0         # [s] satellite count step


class Drift:
    """``n`` independent axes of a random walk (``tau_s`` 0: ``sigma`` is the walk density
    [unit/sqrt(s)]) or a first-order Gauss-Markov process (``sigma`` its steady-state std
    dev [unit], ``tau_s`` its correlation time [s]), stepped exactly on a grid of
    ``grid_s`` [s] from ``x0``. `at(t_s)` is the value of the last grid point <= t_s."""

    __slots__ = ("x", "k", "_inv", "_a", "_sd", "_g")

    def __init__(self, rng: random.Random, n: int, grid_s: float, sigma: float,
                 tau_s: float = 0.0, x0=None):
        self.x = list(x0) if x0 is not None else [0.0] * n
        self.k = 0
        self._inv = 1.0 / grid_s
        if tau_s > 0.0:
            self._a = math.exp(-grid_s / tau_s)
            self._sd = sigma * math.sqrt(1.0 - self._a * self._a)
        else:
            self._a, self._sd = 1.0, sigma * math.sqrt(grid_s)
        self._g = rng.gauss

    def at(self, t_s: float) -> list:
        k = int(t_s * self._inv)
        if k > self.k:
            self._advance(k)
        return self.x

    def _advance(self, k: int) -> None:
        x, a, sd, g = self.x, self._a, self._sd, self._g
        for _ in range(k - self.k):
            for i in range(len(x)):
                x[i] = a * x[i] + g(0.0, sd) if sd > 0.0 else a * x[i]
        self.k = k


@lru_cache(maxsize=64)
def earth_field_ned(lat_deg: float, lon_deg: float, alt_m: float, year: float):
    """The Earth's main field at a place and decimal year from the World Magnetic Model
    (WMM2025, `pygeomag`): (north, east, down) [gauss]."""
    r = _geomag().calculate(glat=lat_deg, glon=lon_deg, alt=alt_m / 1000.0, time=year,
                            allow_date_outside_lifespan=True)
    return (r.x * 1e-5, r.y * 1e-5, r.z * 1e-5)     # nT -> gauss


@lru_cache(maxsize=1)
def _geomag():
    from pygeomag import GeoMag     # 36 ms to load the coefficients: once, when needed
    return GeoMag()


class GpsFix:
    """The GPS error of every fix (epoch k, measured at k / rate_hz [s]): position and
    velocity noise scaled by the geometry of that epoch, its satellites and dilution.
    Epochs are drawn in order from the model's own stream; the last few are kept."""

    def __init__(self, rng: random.Random, sats_rng: random.Random, sec: dict, on: float):
        self.rate_hz = float(sec.get("gps_rate_hz", 5.0))
        self.latency_s = float(sec.get("gps_latency_s", 0.1))
        self.h_sd = on * float(sec.get("gps_noise_h", 0.3))
        self.v_sd = on * float(sec.get("gps_noise_v", 0.5))
        self.vel_sd = on * float(sec.get("gps_noise_vel", 0.05))
        self._g = rng.gauss
        self._sats = Drift(sats_rng, 1, GRID_SATS_S, SATS_SD, SATS_TAU_S)
        self._k = -1
        self._fixes: dict[int, tuple] = {}

    def newest(self, t_s: float) -> int:
        """The newest epoch a receiver has delivered at t_s (measured latency_s before)."""
        return int((t_s - self.latency_s) * self.rate_hz)

    def measured(self, t_s: float) -> int:
        """The newest epoch measured at t_s (what the estimator queues with the latency)."""
        return int(t_s * self.rate_hz + 1e-9)

    def fix(self, k: int) -> tuple:
        """Epoch k: (dn, de, dd [m], dvn, dve, dvd [m/s], sats, hdop, vdop, h_acc,
        v_acc [m], vel_acc [m/s])."""
        if k <= self._k:
            return self._fixes.get(k) or self._fixes[min(self._fixes)]
        g = self._g
        while self._k < k:
            self._k += 1
            x = self._sats.at(self._k / self.rate_hz)[0]
            sats = min(SATS_MAX, max(SATS_MIN, int(round(SATS0 + x))))
            s = math.sqrt(SATS0 / sats)      # fewer satellites, worse geometry
            h, v, w = self.h_sd * s, self.v_sd * s, self.vel_sd * s
            f = (g(0.0, h) if h else 0.0, g(0.0, h) if h else 0.0, g(0.0, v) if v else 0.0,
                 g(0.0, w) if w else 0.0, g(0.0, w) if w else 0.0, g(0.0, w) if w else 0.0,
                 sats, HDOP0 * s, VDOP0 * s, h, v, w)
            self._fixes[self._k] = f
            self._fixes.pop(self._k - 8, None)
        return f


class SensorModels:
    """The vehicle's sensors' slow errors and constants. ``sec``: the ``sensors:`` config
    section; ``seed``: the vehicle seed; ``home``: `sitl.model.frames.Home`."""

    def __init__(self, sec: dict, seed: int, home):
        self.on = on = 1.0 if sec.get("noise", True) else 0.0
        base = int(sec.get("seed", 0)) + int(seed)
        rng = [random.Random((base << 4) + 0x5E45 + i) for i in range(6)]   # "SE(n)S"
        # white-noise std devs of one sample at the IMU's output rate (Kalibr / PX4 SITL
        # convention: sd = density * sqrt(rate))
        self.imu_rate_hz = float(sec.get("imu_rate_hz", 250.0))
        self.gyro_density = on * float(sec.get("gyro_noise_density", 4.887e-5))
        self.accel_density = on * float(sec.get("accel_noise_density", 6.865e-4))
        sq = math.sqrt(self.imu_rate_hz)
        self.gyro_sd, self.accel_sd = self.gyro_density * sq, self.accel_density * sq
        b0g = on * float(sec.get("gyro_bias0", 0.001))
        b0a = on * float(sec.get("accel_bias0", 0.02))
        cg = _vec3(sec.get("gyro_bias", (0.0, 0.0, 0.0)), "gyro_bias")
        ca = _vec3(sec.get("accel_bias", (0.0, 0.0, 0.0)), "accel_bias")
        g0, g1 = rng[0].gauss, rng[1].gauss
        self.gyro_bias = Drift(rng[0], 3, GRID_IMU_S,
                               on * float(sec.get("gyro_bias_walk", 2.66e-5)),
                               x0=[on * float(cg[i]) + (g0(0.0, b0g) if b0g else 0.0)
                                   for i in range(3)])
        self.accel_bias = Drift(rng[1], 3, GRID_IMU_S,
                                on * float(sec.get("accel_bias_walk", 4.33e-4)),
                                x0=[on * float(ca[i]) + (g1(0.0, b0a) if b0a else 0.0)
                                    for i in range(3)])
        self.mag_sd = on * float(sec.get("mag_noise", 0.005))
        self.baro_sd = on * float(sec.get("baro_noise", 0.1))
        self.baro_bias = on * float(sec.get("baro_bias", 0.0))
        self.baro_drift = Drift(rng[2], 1, GRID_BARO_S, on * float(sec.get("baro_drift", 0.3)),
                                float(sec.get("baro_drift_tau", 600.0)))
        self.gps = GpsFix(rng[3], rng[4], sec, on)
        self.mag_ned = earth_field_ned(round(home.lat_deg, 4), round(home.lon_deg, 4),
                                       round(home.alt_amsl, 0),
                                       float(sec.get("mag_year", 2026.0)))
        self.declination = math.atan2(self.mag_ned[1], self.mag_ned[0])   # [rad] east +

    def baro_error(self, t_s: float) -> float:
        """[m] the barometer's slow error at t_s: bias + drift (no white noise)."""
        return self.baro_bias + self.baro_drift.at(t_s)[0]
