"""MODEL.md checks 1-8 on the rigid-body dynamics (dt = 1 ms, RK4)."""
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sitl.model.airframe import Airframe
from sitl.model.dynamics import make_full_deriv, make_simplified_deriv
from sitl.model.physics import Quadrotor, euler_to_quat, quat_to_rotation
from sitl.model.simplified import SimplifiedQuadrotor

DT = 1e-3
TABLE1 = Airframe()
DIRECT = dataclasses.replace(TABLE1, rotor_model=False)
MODELS = [Quadrotor, SimplifiedQuadrotor]


def S(a):
    """Skew matrix: S(a) b = a x b (eq. 18)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def fossen(af: Airframe):
    """M_RB and C_RB(nu) of MODEL.md (Fossen 2011 ch. 3), independent of the fast code."""
    m = af.m
    rg = np.array(af.r_g)
    i_o = np.array(af.inertia) - m * S(rg) @ S(rg)  # parallel axes: inertia about O_B
    M = np.block([[m * np.eye(3), -m * S(rg)], [m * S(rg), i_o]])

    def C(nu):
        w = nu[3:]
        return np.block([[m * S(w), -m * S(w) @ S(rg)], [m * S(rg) @ S(w), -S(i_o @ w)]])
    return M, C


def unit_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def run(model, f, seconds):
    for _ in range(round(seconds / DT)):
        model.step(f, DT)


@pytest.mark.parametrize("cls", MODELS)
def test_free_fall(cls):
    af = dataclasses.replace(DIRECT, k_t=0.0, k_r=0.0)
    quad = cls(af)
    quad.set_state(pos_nwu=(0.0, 0.0, 100.0))
    run(quad, (0.0,) * 4, 1.0)
    assert quad.pos_nwu[2] == pytest.approx(100.0 - af.g / 2.0, abs=1e-9)
    assert quad.v_nwu[2] == pytest.approx(-af.g, abs=1e-9)


@pytest.mark.parametrize("cls", MODELS)
def test_vertical_step_with_drag(cls):
    af = DIRECT
    quad = cls(af)
    du = 0.8  # [N] collective above hover
    quad.set_state(pos_nwu=(0.0, 0.0, 50.0))
    f = (af.m * af.g + du) / 4.0
    for t_end in (0.5, 1.0, 2.0):
        run(quad, (f,) * 4, t_end - (0.0 if t_end == 0.5 else (0.5 if t_end == 1.0 else 1.0)))
        expect = du / af.k_t * (1.0 - math.exp(-af.k_t * t_end / af.m))
        assert quad.v_nwu[2] == pytest.approx(expect, abs=1e-9)


@pytest.mark.parametrize("cls", MODELS)
def test_yaw_step(cls):
    af = DIRECT
    quad = cls(af)
    quad.set_state(pos_nwu=(0.0, 0.0, 50.0))
    h, df = af.m * af.g / 4.0, 0.05
    tau = af.d * 4.0 * df  # tau_r = d (f1 - f2 + f3 - f4)
    run(quad, (h + df, h - df, h + df, h - df), 1.0)
    expect = tau / af.k_r * (1.0 - math.exp(-af.k_r * 1.0 / af.izz))
    assert quad.omega_b[2] == pytest.approx(expect, rel=1e-9)
    assert quad.omega_b[0] == 0.0 and quad.omega_b[1] == 0.0


@pytest.mark.parametrize("cls", MODELS)
def test_torque_free_precession(cls):
    af = dataclasses.replace(DIRECT, g=0.0, k_t=0.0, k_r=0.0)
    quad = cls(af)
    p0, r0 = 0.1, 2.0
    quad.set_state(pos_nwu=(0.0, 0.0, 10.0), omega_b=(p0, 0.0, r0))
    big_omega = (af.ixx - af.izz) / af.ixx * r0
    for t in (1.0, 2.0, 3.0):
        run(quad, (0.0,) * 4, 1.0)
        p, q, r = quad.omega_b
        assert p == pytest.approx(p0 * math.cos(big_omega * t), abs=1e-9)
        assert q == pytest.approx(-p0 * math.sin(big_omega * t), abs=1e-9)
        assert r == pytest.approx(r0, abs=1e-12)


def kinetic_energy(af, quad):
    """1/2 nu^T M_RB nu, from the Fossen matrices."""
    M, _ = fossen(af)
    nu = np.array(quad.v_b + quad.omega_b)
    return 0.5 * nu @ M @ nu


def test_energy_conserved_with_cg_offset_and_products_of_inertia():
    af = dataclasses.replace(DIRECT, g=0.0, k_t=0.0, k_r=0.0, r_g=(0.01, -0.02, 0.03),
                             ixy=1e-4, ixz=-2e-4, iyz=5e-5)
    assert not af.problems()
    quad = Quadrotor(af)
    quad.set_state(pos_nwu=(0.0, 0.0, 1000.0), v_b=(1.0, -0.5, 0.3), omega_b=(1.0, -2.0, 1.5))
    e0 = kinetic_energy(af, quad)
    run(quad, (0.0,) * 4, 5.0)
    assert not quad.on_ground
    assert abs(kinetic_energy(af, quad) - e0) / e0 < 1e-8
    # The motion is not trivial: the rates have changed by a lot.
    assert abs(quad.omega_b[0] - 1.0) > 0.1


finite = st.floats(-5.0, 5.0, allow_nan=False)
small = st.floats(-0.05, 0.05, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6), st.lists(small, min_size=3, max_size=3),
       st.lists(st.floats(-1e-3, 1e-3), min_size=3, max_size=3))
def test_coriolis_is_skew(nu, rg, products):
    af = dataclasses.replace(TABLE1, r_g=tuple(rg), ixy=products[0], ixz=products[1],
                             iyz=products[2])
    _, C = fossen(af)
    nu = np.array(nu)
    c = C(nu)
    scale = max(1.0, float(np.abs(c).max() * np.abs(nu).max() ** 2))
    assert abs(nu @ c @ nu) <= 1e-12 * scale


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_fast_derivative_solves_the_fossen_form(seed):
    """M_RB nu_dot + C_RB(nu) nu = tau with tau of eq. 46 (gravity moment r_g x F_g)."""
    rng = np.random.default_rng(seed)
    af = dataclasses.replace(TABLE1, r_g=tuple(rng.uniform(-0.03, 0.03, 3)),
                             ixy=rng.uniform(-5e-4, 5e-4), ixz=rng.uniform(-3e-4, 3e-4),
                             iyz=rng.uniform(-3e-4, 3e-4))
    if af.problems():
        return
    q = unit_quat(rng)
    nu = rng.uniform(-3.0, 3.0, 6)
    f = rng.uniform(0.0, af.f_max, 4)
    fz, tx, ty, tz = f.sum(), af.l * (f[3] - f[1]), af.l * (f[2] - f[0]), af.d * (
        f[0] - f[1] + f[2] - f[3])
    k = np.array(make_full_deriv(af)(*q, *nu, fz, tx, ty, tz))
    R = np.array(quat_to_rotation(*q))
    F_g = R.T @ np.array([0.0, 0.0, -af.m * af.g])
    rg = np.array(af.r_g)
    # Thrust moments from the motor positions, d_j x f_j (eq. 41 corrected).
    pos = [np.array([af.l, 0, 0]), np.array([0, -af.l, 0]), np.array([-af.l, 0, 0]),
           np.array([0, af.l, 0])]
    spin = [1.0, -1.0, 1.0, -1.0]
    m_thrust = sum(np.cross(p, [0.0, 0.0, fj]) for p, fj in zip(pos, f))
    q_drag = sum(np.array([0.0, 0.0, s * af.d * fj]) for s, fj in zip(spin, f))
    force = np.array([0.0, 0.0, f.sum()]) + F_g - af.k_t * nu[:3]
    moment = m_thrust + q_drag - af.k_r * nu[3:] + np.cross(rg, F_g)
    tau = np.concatenate([force, moment])
    M, C = fossen(af)
    resid = M @ k[7:] + C(nu) @ nu - tau
    assert np.abs(resid).max() < 1e-12 * max(1.0, np.abs(tau).max(), np.abs(C(nu) @ nu).max())
    # Position and quaternion kinematics.
    assert np.allclose(k[0:3], R @ nu[:3], rtol=0, atol=1e-13)
    w, x, y, z = q
    qdot = 0.5 * np.array([-x * nu[3] - y * nu[4] - z * nu[5], w * nu[3] + y * nu[5] - z * nu[4],
                           w * nu[4] + z * nu[3] - x * nu[5], w * nu[5] + x * nu[4] - y * nu[3]])
    assert np.allclose(k[3:7], qdot, rtol=0, atol=1e-14)


def dR_dq(q, qdot):
    """Exact time derivative of R(q) along qdot (R is quadratic in q)."""
    a = np.array(quat_to_rotation(*(q + qdot)))
    b = np.array(quat_to_rotation(*(q - qdot)))
    return (a - b) / 2.0  # R = const + Q(q), Q quadratic: Q(q+d) - Q(q-d) = 2 dQ/dq . d


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_rdot_is_R_S_omega(seed):
    """R_dot = R S(omega) (eq. 21), by finite difference of the integrated attitude."""
    rng = np.random.default_rng(seed)
    q0 = unit_quat(rng)
    omega = rng.uniform(-3.0, 3.0, 3)
    k = make_full_deriv(TABLE1)(*q0, 0.0, 0.0, 0.0, *omega, 0.0, 0.0, 0.0, 0.0)
    qdot = np.array(k[3:7])
    eps = 1e-6
    fd = (np.array(quat_to_rotation(*(q0 + eps * qdot)))
          - np.array(quat_to_rotation(*(q0 - eps * qdot)))) / (2 * eps)
    R = np.array(quat_to_rotation(*q0))
    assert np.abs(fd - R @ S(omega)).max() < 1e-8
    assert np.abs(R @ R.T - np.eye(3)).max() < 1e-14


def euler_rates_from_rdot(R, Rd):
    """Exact rates of (phi, theta, psi) = (atan2(R32,R33), -asin(R31), atan2(R21,R11))."""
    phid = (R[2, 2] * Rd[2, 1] - R[2, 1] * Rd[2, 2]) / (R[2, 1] ** 2 + R[2, 2] ** 2)
    thetad = -Rd[2, 0] / math.sqrt(1.0 - R[2, 0] ** 2)
    psid = (R[0, 0] * Rd[1, 0] - R[1, 0] * Rd[0, 0]) / (R[0, 0] ** 2 + R[1, 0] ** 2)
    return np.array([phid, thetad, psid])


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_full_equals_simplified_when_rg_zero_and_inertia_diagonal(seed):
    rng = np.random.default_rng(seed)
    af = dataclasses.replace(TABLE1, k_t=rng.uniform(0, 0.5), k_r=rng.uniform(0, 0.01))
    phi, psi = rng.uniform(-math.pi, math.pi, 2)
    theta = rng.uniform(-1.4, 1.4)
    full, simple = Quadrotor(af), SimplifiedQuadrotor(af)
    f = rng.uniform(0.0, af.f_max, 4)
    state = dict(pos_nwu=(1.0, 2.0, 30.0), quat=euler_to_quat(phi, theta, psi),
                          v_b=tuple(rng.uniform(-5, 5, 3)), omega_b=tuple(rng.uniform(-3, 3, 3)),
                 f_rotor=tuple(f))
    full.set_state(**state)
    simple.set_state(**state)
    kf = np.array(full.derivative())
    ks = np.array(simple.derivative())
    R = np.array(full.rotation)
    v, w = np.array(full.v_b), np.array(full.omega_b)
    # Inertial velocity and acceleration.
    assert np.abs(kf[0:3] - ks[0:3]).max() < 1e-12 * max(1.0, np.abs(ks[0:3]).max())
    acc_full = R @ (kf[7:10] + np.cross(w, v))
    assert np.abs(acc_full - ks[3:6]).max() < 1e-12 * max(1.0, np.abs(ks[3:6]).max())
    # Body angular acceleration.
    assert np.abs(kf[10:13] - ks[9:12]).max() < 1e-12 * max(1.0, np.abs(ks[9:12]).max())
    # Euler rates (eq. 12) against the quaternion kinematics.
    Rd = dR_dq(np.array(full.quat), kf[3:7])
    er = euler_rates_from_rdot(R, Rd)
    assert np.abs(er - ks[6:9]).max() < 1e-12 * max(1.0, np.abs(ks[6:9]).max()) / math.cos(theta)


def test_full_and_simplified_trajectories_agree():
    """Integrated over 2 s with the same varying inputs the two models stay together."""
    af = TABLE1
    full, simple = Quadrotor(af), SimplifiedQuadrotor(af)
    for q in (full, simple):
        q.set_state(pos_nwu=(0.0, 0.0, 50.0), omega_b=(0.2, -0.1, 0.3),
                    f_rotor=(af.m * af.g / 4,) * 4)
    h = af.m * af.g / 4
    for i in range(2000):
        t = i * DT
        f = (h * (1 + 0.05 * math.sin(3 * t)), h * (1 - 0.04 * math.cos(2 * t)),
             h * (1 + 0.03 * math.sin(5 * t)), h)
        full.step(f, DT)
        simple.step(f, DT)
    assert np.allclose(full.pos_nwu, simple.pos_nwu, atol=1e-8)
    assert np.allclose(full.v_b, simple.v_b, atol=1e-8)
    assert np.allclose(full.omega_b, simple.omega_b, atol=1e-9)
    assert np.allclose(full.quat, simple.quat, atol=1e-9)
    assert abs(full.pos_nwu[0]) > 0.01  # it did move


def test_simplified_derivative_function_on_arrays():
    """The derivative code is generic: numpy arrays give the same numbers as floats."""
    d = make_simplified_deriv(TABLE1, np.sin, np.cos, np.tan)
    d1 = make_simplified_deriv(TABLE1)
    args = [0.0, 0.0, 1.0, 0.1, -0.2, 0.3, 0.2, -0.1, 0.5, 0.3, 0.2, 0.1, 5.0, 0.01, 0.02, 0.003]
    a = d(*(np.array([x, x]) for x in args))
    b = d1(*args)
    assert np.allclose(np.array(a)[:, 0], b, rtol=1e-15, atol=0)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_principal_axes_specialisation_equals_general_code(seed):
    rng = np.random.default_rng(seed)
    af = dataclasses.replace(TABLE1, ixx=rng.uniform(1e-3, 1e-2), iyy=rng.uniform(1e-3, 1e-2),
                             izz=rng.uniform(1e-3, 1e-2), k_t=rng.uniform(0, 1))
    fast, gen = make_full_deriv(af), make_full_deriv(af, general=True)
    assert fast is not gen and fast.__code__ is not gen.__code__
    args = (*unit_quat(rng), *rng.uniform(-5, 5, 6), rng.uniform(0, 10), *rng.uniform(-1, 1, 3))
    a, b = np.array(fast(*args)), np.array(gen(*args))
    assert np.abs(a - b).max() < 1e-12 * max(1.0, np.abs(b).max())
