"""The vehicle's sensor models (sitl/sensors/models.py, read by sitl/sensors/suite.py and
the estimator): the statistics of each sensor's error (IMU white noise at its rate and
bias random walk, baro noise and Gauss-Markov drift, AMSL from the ISA, GPS rate, latency,
noise, satellites and dilution), the Earth's field from home (WMM), determinism, and that
no reader changes what another measures. Unit tests: no sockets, no flight."""
import math
import random
import statistics

import pytest

from sitl.api import VehicleState
from sitl.config import load_config
from sitl.model.frames import Home
from sitl.sensors import Sensors
from sitl.sensors.models import Drift, SensorModels, earth_field_ned
from sitl.sensors.world import pressure_hpa
from sitl.vehicle import Vehicle

ZURICH = Home(47.397742, 8.545594, 488.0)
NO_SLOW = {"gyro_bias0": 0.0, "accel_bias0": 0.0, "gyro_bias_walk": 0.0,
           "accel_bias_walk": 0.0, "baro_drift": 0.0}


class _Still(VehicleState):
    """At rest, level, at home: what a sensor on the bench sees; t_us set by the test."""

    def __init__(self):
        self.t_us, self.pos_ned, self.v_ned = 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        self.q_frd_ned, self.omega_frd = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        self.accel_frd, self.alt_amsl = (0.0, 0.0, -9.81), 488.0
        self.euler = (0.0, 0.0, 0.0)


def _sensors(sec, seed=1):
    st = _Still()
    return Sensors(sec, seed, ZURICH, st), st


def _allan(x, m):
    """Overlapping-free Allan deviation of samples x at cluster size m."""
    means = [statistics.fmean(x[i:i + m]) for i in range(0, len(x) - m + 1, m)]
    d = [(b - a) ** 2 for a, b in zip(means, means[1:])]
    return math.sqrt(0.5 * statistics.fmean(d))


def test_imu_white_noise_is_the_density_at_the_imu_rate():
    sec = {**NO_SLOW, "imu_rate_hz": 250.0, "gyro_noise_density": 2.443e-4,
           "accel_noise_density": 1.716e-3}
    s, st = _sensors(sec)
    gx, az = [], []
    # 320 s of samples: the Allan deviation at tau = 1 s from 320 clusters scatters ~4 %
    # (from 80, the 80 s once used, ~11 % over seeds: a 15 % bound then fails some seeds)
    for i in range(80000):
        st.t_us = i * 4000
        _t, a, g, _m, _alt, _p = s.imu()
        gx.append(g[0])
        az.append(a[2])
    sq = math.sqrt(250.0)
    assert statistics.stdev(gx) == pytest.approx(2.443e-4 * sq, rel=0.03)
    assert statistics.stdev(az) == pytest.approx(1.716e-3 * sq, rel=0.03)
    assert statistics.fmean(az) == pytest.approx(-9.81, abs=1e-3)
    # white noise: the Allan deviation falls as 1/sqrt(tau); at tau = 1 s it is the density
    assert _allan(gx, 250) == pytest.approx(2.443e-4, rel=0.15)
    assert _allan(gx, 25) / _allan(gx, 250) == pytest.approx(math.sqrt(10.0), rel=0.15)


@pytest.mark.parametrize("walk", [2.66e-5, 4.33e-4])
def test_random_walk_grows_as_sqrt_time(walk):
    n, t = 400, 100.0
    ends = [Drift(random.Random(i), 1, 0.1, walk).at(t)[0] for i in range(n)]
    half = [Drift(random.Random(i), 1, 0.1, walk).at(t / 4)[0] for i in range(n)]
    assert statistics.pstdev(ends) == pytest.approx(walk * math.sqrt(t), rel=0.12)
    assert statistics.pstdev(ends) / statistics.pstdev(half) == pytest.approx(2.0, rel=0.15)


def test_gauss_markov_drift_std_and_correlation_time():
    sigma, tau = 0.3, 60.0
    d = Drift(random.Random(5), 1, 1.0, sigma, tau)
    x = [d.at(float(t))[0] for t in range(1, 60001)]
    assert statistics.pstdev(x) == pytest.approx(sigma, rel=0.1)
    m = statistics.fmean(x)
    var = statistics.fmean([(a - m) ** 2 for a in x])
    lag = int(tau)
    r = statistics.fmean([(a - m) * (b - m) for a, b in zip(x, x[lag:])]) / var
    assert r == pytest.approx(math.exp(-1.0), abs=0.08)


def test_drift_value_depends_on_time_only_not_on_reads():
    a = Drift(random.Random(3), 3, 0.1, 1e-3)
    b = Drift(random.Random(3), 3, 0.1, 1e-3)
    for k in range(1, 1001):
        a.at(k * 0.0137)                 # read often
    assert a.at(13.7) == b.at(13.7)       # read once


def test_baro_noise_drift_and_isa_altitude():
    sec = {"baro_noise": 0.1, "baro_drift": 0.0}
    s, st = _sensors(sec)
    alts = []
    for i in range(5000):
        st.t_us = i * 20000
        b = s.baro()
        alts.append(b.alt_amsl)
        assert b.pressure_hpa == pressure_hpa(b.alt_amsl)
    assert statistics.stdev(alts) == pytest.approx(0.1, rel=0.05)
    assert statistics.fmean(alts) == pytest.approx(488.0, abs=0.01)
    # ISA: 1013.25 hPa at sea level, 954.6 hPa at 500 m, 226.3 hPa at 11 km
    assert pressure_hpa(0.0) == pytest.approx(1013.25)
    assert pressure_hpa(500.0) == pytest.approx(954.6, abs=0.1)
    assert pressure_hpa(11000.0) == pytest.approx(226.3, abs=0.5)
    # the drift: a slow Gauss-Markov error of baro_drift over seeds, shared by all readers
    errs = [SensorModels({"baro_drift": 0.3, "baro_drift_tau": 600.0}, i, ZURICH)
            .baro_error(3000.0) for i in range(300)]
    assert statistics.pstdev(errs) == pytest.approx(0.3, rel=0.15)


def test_gps_rate_latency_noise_satellites_and_dilution():
    sec = {"gps_rate_hz": 5.0, "gps_latency_s": 0.1, "gps_noise_h": 0.3, "gps_noise_v": 0.5}
    s, st = _sensors(sec)
    samples, sats = [], set()
    last = None
    for i in range(60000):               # 600 s, asked at 100 Hz
        st.t_us = i * 10000
        g = s.gps()
        assert g.t_us <= st.t_us - 100000 or st.t_us < 100000     # measured 0.1 s ago
        assert g.t_us % 200000 == 0                               # on the 5 Hz grid
        if g.t_us != last:
            last = g.t_us
            n, e, _d = ZURICH.lla_to_ned(g.lat_deg, g.lon_deg, g.alt_amsl)
            k = math.sqrt(13.0 / g.satellites)
            samples.append((n / k, e / k))
            sats.add(g.satellites)
            assert g.hdop == pytest.approx(0.8 * k) and g.h_acc == pytest.approx(max(0.3, 0.3 * k))
            assert g.fix_type == 3
    assert len(samples) == pytest.approx(3000, abs=2)             # 5 Hz
    assert statistics.pstdev([a for a, _ in samples]) == pytest.approx(0.3, rel=0.06)
    assert statistics.pstdev([b for _, b in samples]) == pytest.approx(0.3, rel=0.06)
    assert min(sats) >= 10 and max(sats) <= 16 and len(sats) >= 4   # varies plausibly


def test_same_seed_same_samples_other_seed_other():
    def run(seed):
        s, st = _sensors({}, seed)
        out = []
        for i in range(50):
            st.t_us = i * 20000
            out.append((s.imu(), s.gps()))
        return out
    assert run(4) == run(4) and run(4) != run(5)


def test_earth_field_wmm_at_known_places():
    """WMM2025 (pygeomag) against NOAA's published values (2026.0, within 0.5 deg)."""
    for lat, lon, dec, inc, total_nt in ((47.3977, 8.5456, 3.5, 63.5, 48400),    # Zurich
                                         (-33.87, 151.21, 12.8, -64.4, 57000)):  # Sydney
        n, e, d = earth_field_ned(lat, lon, 0.0, 2026.0)
        h = math.hypot(n, e)
        assert math.degrees(math.atan2(e, n)) == pytest.approx(dec, abs=0.5)
        assert math.degrees(math.atan2(d, h)) == pytest.approx(inc, abs=0.5)
        assert math.sqrt(h * h + d * d) * 1e5 == pytest.approx(total_nt, rel=0.02)


def test_magnetometer_and_estimator_use_the_field_at_home():
    over = {"home": {"home_lat": -33.87, "home_lon": 151.21, "home_alt": 20.0},
            "estimator": {"source": "ekf"}, "sensors": {"mag_noise": 0.0}}
    v = Vehicle(load_config(overrides=over), instance=74)
    _t, _a, _g, m, _alt, _p = v.sensors.imu()
    est = v.nav.step.__self__
    assert est.models is v.sensors.models                       # one sensor, two readers
    assert math.degrees(math.atan2(m[1], m[0])) == pytest.approx(12.8, abs=0.5)  # body x N
    assert math.degrees(est.models.declination) == pytest.approx(12.8, abs=0.5)
    assert m[2] < 0.0                                           # southern hemisphere: up


def test_message_reads_never_change_the_estimators_sensors():
    """The estimator's IMU bias, baro drift and GPS fixes are the vehicle's; a client
    reading HIGHRES_IMU / GPS_RAW_INT at any rate changes nothing it measures."""
    def fly(read_every):
        v = Vehicle(load_config(overrides={"estimator": {"source": "ekf"}}), instance=74,
                    seed=3)
        v.commander.arm()
        v.commander.takeoff(5.0)
        for i in range(400):
            v.run_until(v.t_us + 10000)
            if read_every and i % read_every == 0:
                v.sensors.imu()
                v.sensors.gps()
                v.sensors.baro()
        return v.nav.pos_ned, v.nav.q_frd_ned, v.state.pos_ned
    assert fly(0) == fly(1) == fly(7)
