"""Unit tests of the motor estimator (sitl/control/diagnosis.py) on synthetic data with a
known Lambda: an independent simulation here (Euler's equations in FRD, first-order rotor
speed lag, thrust ~ speed^2, seeded Gaussian IMU noise at the default levels), no vehicle,
no sockets."""
import math
import random

import pytest

from sitl.control.diagnosis import EstimatorGains, MotorEstimator
from sitl.model.mixer import Mixer

M, G, L, D = 0.5, 9.81, 0.255, 2.4e-3
J = (5.9e-3, 5.9e-3, 1.16e-3)
K_R, TAU, F_MAX = 1e-3, 0.02, 2.4525
DT = 0.001
GYRO_SD, ACCEL_SD = 0.003, 0.05


class _Af:
    m, g, k_r, f_max = M, G, K_R, F_MAX
    inertia = ((J[0], 0.0, 0.0), (0.0, J[1], 0.0), (0.0, 0.0, J[2]))

    def __init__(self, tau=TAU):
        self.tau_motor = tau
        self.rotor_model = tau > 0.0


class Synthetic:
    """Rotational dynamics driven by lambda_i times the lagged commanded thrusts; the
    estimator's IMU is a noisy gyro and accelerometer (z: -sum f / m)."""

    def __init__(self, lam, seed=0, tau=TAU, gyro_sd=GYRO_SD, accel_sd=ACCEL_SD):
        self.lam = list(lam)
        self.rng = random.Random(seed)
        self.tau = tau
        self.w = [0.0, 0.0, 0.0]
        self.s = [math.sqrt(M * G / 4)] * 4     # rotor "speed" = sqrt(thrust) [sqrt(N)]
        self.f = [M * G / 4] * 4
        self.t = 0.0
        self.gyro_sd, self.accel_sd = gyro_sd, accel_sd
        B = Mixer(L, D).B
        self.b = [(B[1][i], -B[2][i], -B[3][i]) for i in range(4)]   # FRD moment rows
        self.nan_next = False

    def command(self):
        """Hover plus small independent sinusoids per motor (what attitude control does)."""
        t = self.t
        return tuple(M * G / 4 / max(self.lam[i], 0.3) + 0.15 * math.sin(2 * math.pi *
                     (1.3 + 0.7 * i) * t + i) for i in range(4))

    def step(self, c, n_sub=4):
        h = DT / n_sub
        for _ in range(n_sub):
            for i in range(4):
                sc = math.sqrt(max(c[i], 0.0))
                if self.tau > 0.0:
                    self.s[i] += (sc - self.s[i]) * h / self.tau
                else:
                    self.s[i] = sc
                self.f[i] = self.lam[i] * self.s[i] ** 2
            p, q, r = self.w
            mx = sum(self.b[i][0] * self.f[i] for i in range(4))
            my = sum(self.b[i][1] * self.f[i] for i in range(4))
            mz = sum(self.b[i][2] * self.f[i] for i in range(4))
            self.w = [p + h * (mx - K_R * p - (J[2] - J[1]) * q * r) / J[0],
                      q + h * (my - K_R * q - (J[0] - J[2]) * r * p) / J[1],
                      r + h * (mz - K_R * r - (J[1] - J[0]) * p * q) / J[2]]
        self.t += DT

    def imu(self):
        g = self.rng.gauss
        if self.nan_next:
            self.nan_next = False
            return (0, (0.0, 0.0, math.nan), (math.nan, 0.0, 0.0))
        acc = (0.0, 0.0, -sum(self.f) / M + g(0.0, self.accel_sd))
        gyr = tuple(x + g(0.0, self.gyro_sd) for x in self.w)
        return (int(self.t * 1e6), acc, gyr)


def _run(sim, est, seconds, in_air=True, each=None):
    for _ in range(int(round(seconds / DT))):
        c = sim.command()
        sim.step(c)
        est.tick(c, in_air)
        if each:
            each(est)


def _estimator(sim, tau=TAU, gains=None):
    est = MotorEstimator(_Af(tau), Mixer(L, D), DT, sim.imu, gains or EstimatorGains())
    est.set_noise(sim.gyro_sd, sim.accel_sd)
    return est


@pytest.mark.parametrize("seed", range(3))
def test_known_partial_lambdas_are_estimated_with_noise_and_lag(seed):
    lam = (0.7, 1.0, 0.8, 0.95)
    sim = Synthetic(lam, seed=seed)
    est = _estimator(sim)
    _run(sim, est, 3.0)
    err = [abs(a - b) for a, b in zip(est.lam, lam)]
    print("lam_hat", [round(x, 3) for x in est.lam], "sigma", [round(x, 3) for x in est.sigma()])
    assert max(err) < 0.03
    assert not est.held
    assert est.degraded == [True, False, True, False]
    # the estimate is within its claimed uncertainty
    assert all(e < 4 * s for e, s in zip(err, est.sigma()))


def test_without_the_lag_model_the_estimate_is_worse():
    """The rotor lag matters: an estimator that ignores it (tau 0) on lagged data is
    further off than the one that models it."""
    lam = (0.6, 1.0, 1.0, 1.0)
    errs = []
    for tau in (TAU, 0.0):
        sim = Synthetic(lam, seed=5)
        est = _estimator(sim, tau=tau)
        _run(sim, est, 3.0)
        errs.append(max(abs(a - b) for a, b in zip(est.lam, lam)))
    assert errs[0] < 0.03 and errs[1] > 2 * errs[0]


def test_step_fault_flagged_fast_and_tracked():
    sim = Synthetic((1.0, 1.0, 1.0, 1.0), seed=1)
    est = _estimator(sim)
    _run(sim, est, 2.0)
    assert est.degraded == [False] * 4 and max(abs(x - 1.0) for x in est.lam) < 0.03
    sim.lam[1] = 0.5
    t = {"flag": None, "n": 0}

    def each(e):
        t["n"] += 1
        if e.degraded[1] and t["flag"] is None:
            t["flag"] = t["n"] * DT
        assert not (e.degraded[0] or e.degraded[2] or e.degraded[3])
    _run(sim, est, 1.5, each=each)
    assert t["flag"] is not None and t["flag"] <= 0.3
    assert abs(est.lam[1] - 0.5) <= 0.05
    # recovery: healthy again
    sim.lam[1] = 1.0
    _run(sim, est, 2.0)
    assert est.degraded == [False] * 4 and abs(est.lam[1] - 1.0) < 0.05


def test_nan_sample_holds_the_estimate():
    sim = Synthetic((0.8, 1.0, 1.0, 1.0), seed=2)
    est = _estimator(sim)
    _run(sim, est, 2.0)
    before = list(est.lam)
    sim.nan_next = True
    seen = []
    _run(sim, est, 0.021, each=lambda e: seen.append((e.held, e.hold_reason)))
    assert (True, "bad IMU sample") in seen
    assert all(math.isfinite(x) for x in est.lam) and est.lam == before
    d = est.diagnosis()
    assert all(math.isfinite(x) for x in d.lam_hat + d.sigma)
    _run(sim, est, 0.5)
    assert not est.held and abs(est.lam[0] - 0.8) < 0.03


def test_nan_command_never_reaches_the_estimate():
    sim = Synthetic((1.0, 1.0, 1.0, 1.0), seed=3)
    est = _estimator(sim)
    _run(sim, est, 1.0)
    for _ in range(40):
        est.tick((math.nan, 1.2, math.inf, 1.2), True)
    assert all(math.isfinite(x) for x in est.lam + est.P)


def test_on_the_ground_the_estimate_is_held():
    sim = Synthetic((0.5, 1.0, 1.0, 1.0), seed=4)
    est = _estimator(sim)
    _run(sim, est, 1.0, in_air=False)
    assert est.held and est.hold_reason == "on the ground"
    assert est.lam == [1.0, 1.0, 1.0, 1.0] and est.degraded == [False] * 4


def test_lost_motor_verdict_below_the_hover_with_yaw_bound():
    sim = Synthetic((1.0, 1.0, 1.0, 1.0), seed=6)
    est = _estimator(sim)
    _run(sim, est, 1.0)
    assert est.lost_motor() == 0
    sim.lam[2] = 0.05     # nearly lost (a lost rotor makes the synthetic command blow up)
    _run(sim, est, 0.1)
    assert est.lost_motor() == 3
    assert abs(est.lam_yaw - M * G / (4 * F_MAX)) < 1e-12


def test_lam_allocator_is_the_healthy_one_at_lambda_1_and_delivers_with_lam_hat():
    """f = (B Lambda_hat)^-1 u: with lam_hat 1 exactly the healthy allocation; with
    lam_hat < 1 the *delivered* thrusts lam_i f_i give the demanded u."""
    from sitl.control.alloc_lam import LamAllocator
    from sitl.control.allocation import Allocator

    class _Est:
        lam = [1.0, 1.0, 1.0, 1.0]
    mixer = Mixer(L, D)
    est = _Est()
    la, ha = LamAllocator(mixer, F_MAX, L, D, est), Allocator(mixer, F_MAX, L, D)
    rng = random.Random(7)
    for _ in range(200):
        u = (rng.uniform(0, 9), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3),
             rng.uniform(-0.01, 0.01))
        assert la.allocate(*u) == ha.allocate(*u)
        assert (la.sat, la.yaw_scale, la.rp_scale) == (ha.sat, ha.yaw_scale, ha.rp_scale)
    est.lam[:] = [0.7, 1.0, 0.9, 1.0]
    u = (4.905, 0.01, -0.02, 0.001)
    f = la.allocate(*u)
    delivered = [lam * x for lam, x in zip(est.lam, f)]
    B = mixer.B
    from sitl.model.frames import torque_frd_to_flu
    want = (u[0],) + torque_frd_to_flu(*u[1:])
    got = tuple(sum(B[r][i] * delivered[i] for i in range(4)) for r in range(4))
    assert la.sat == 0 and all(abs(a - b) < 1e-9 for a, b in zip(got, want))


def test_disarmed_motors_stopped_start_the_next_flight_afresh():
    sim = Synthetic((0.5, 1.0, 1.0, 1.0), seed=8)
    est = _estimator(sim)
    _run(sim, est, 1.0)
    assert est.degraded[0] and est.lam[0] < 0.6
    for _ in range(400):          # on the ground, motors stopped: the lag runs down
        est.tick((0.0, 0.0, 0.0, 0.0), False)
    assert est.degraded == [False] * 4 and est.lam == [1.0] * 4 and est.held
