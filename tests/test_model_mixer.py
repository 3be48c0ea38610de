"""MODEL.md checks 9 (mixer and signs at the MAVLink boundary) and 10 (fault bound)."""
import dataclasses
import itertools

import numpy as np
import pytest

from sitl.api import VehicleState
from sitl.model import frames
from sitl.model.airframe import MOTORS, Airframe, b_matrix, propulsion_source
from sitl.model.mixer import Mixer
from sitl.model.physics import Quadrotor
from sitl.model.simplified import SimplifiedQuadrotor

AF = dataclasses.replace(Airframe(), rotor_model=False)
HOME = frames.Home(47.397742, 8.545594, 488.0)


def test_b_matches_the_paper_and_inverts():
    mix = Mixer(AF.l, AF.d)
    l, d = AF.l, AF.d
    paper = np.array([[1, 1, 1, 1], [0, -l, 0, l], [-l, 0, l, 0], [d, -d, d, -d]])
    B = np.array(mix.B)
    assert np.array_equal(B, paper)
    assert np.linalg.det(B) == pytest.approx(8 * d * l * l, rel=1e-12)
    assert np.abs(np.array(mix.B_inv) @ B - np.eye(4)).max() < 1e-12
    rng = np.random.default_rng(1)
    for _ in range(50):
        u = rng.normal(size=4)
        f = mix.allocate(*u)
        assert np.allclose(mix.forward(*f), u, rtol=0, atol=1e-12)


def test_mixer_agrees_with_physics_moments():
    """B u from the mixer equals the moments the physics applies (one motor table)."""
    mix = Mixer(AF.l, AF.d)
    rng = np.random.default_rng(2)
    quad = Quadrotor(AF)
    for _ in range(20):
        f = rng.uniform(0, AF.f_max, 4)
        quad.set_state(pos_nwu=(0, 0, 10), f_rotor=tuple(f))
        assert np.allclose(quad.propulsion(), mix.forward(*f), rtol=0, atol=1e-15)
    # and with the motor table itself: d_j x f_j plus the spin torques
    for (x, y, s), e in zip(MOTORS, np.eye(4)):
        m = np.cross([x * AF.l, y * AF.l, 0.0], [0.0, 0.0, 1.0]) + [0.0, 0.0, s * AF.d]
        assert np.allclose(np.array(mix.B)[1:] @ e, m, atol=1e-15)


def spin_up(cls, f):
    quad = cls(AF)
    quad.set_state(pos_nwu=(0.0, 0.0, 20.0))
    for _ in range(100):
        quad.step(f, 0.001)
    st = VehicleState()
    frames.update_state(quad, HOME, st, 100_000)
    return quad, st


@pytest.mark.parametrize("cls", [Quadrotor, SimplifiedQuadrotor])
def test_roll_right_from_motor4(cls):
    h, df = AF.m * AF.g / 4, 0.02
    quad, st = spin_up(cls, (h, h - df, h, h + df))  # +f4 / -f2
    assert quad.omega_b[0] > 0.0           # positive roll rate (FLU p)
    assert st.omega_frd[0] > 0.0 and st.euler[0] > 0.0   # roll right at the boundary
    assert abs(st.omega_frd[1]) < 1e-12 and abs(st.omega_frd[2]) < 1e-12


@pytest.mark.parametrize("cls", [Quadrotor, SimplifiedQuadrotor])
def test_nose_up_from_motor1(cls):
    h, df = AF.m * AF.g / 4, 0.02
    quad, st = spin_up(cls, (h + df, h, h - df, h))  # front up
    assert st.omega_frd[1] > 0.0 and st.euler[1] > 0.0   # pitch up positive in FRD


@pytest.mark.parametrize("cls", [Quadrotor, SimplifiedQuadrotor])
def test_plus_d_on_m1_m3_gives_negative_ned_yaw_rate(cls):
    h, df = AF.m * AF.g / 4, 0.05
    quad, st = spin_up(cls, (h + df, h - df, h + df, h - df))
    assert quad.omega_b[2] > 0.0         # counter-clockwise seen from above (FLU r)
    assert st.omega_frd[2] < 0.0         # negative NED yaw rate (yaw left)
    assert st.euler[2] < 0.0
    # and the mixer maps a positive FRD yaw torque to more thrust on M2/M4
    f = Mixer(AF.l, AF.d).allocate(AF.m * AF.g, *frames.torque_frd_to_flu(0.0, 0.0, 0.01))
    assert f[1] > f[0] and f[3] > f[2]


def test_fault_bound_static():
    """Hover with yaw held needs every lambda_i >= m g / (4 f_max): the thrusts that give
    u = (m g, 0, 0, 0) are unique (B invertible), so motor i must command m g / (4 lambda_i)."""
    mix = Mixer(AF.l, AF.d)
    bound = AF.m * AF.g / (4 * AF.f_max)
    assert bound == pytest.approx(0.5)  # thrust-to-weight 2
    f_need = np.array(mix.allocate(AF.m * AF.g, 0.0, 0.0, 0.0))
    for i, lam in itertools.product(range(4), (0.0, 0.2, bound - 1e-9, bound, 0.7, 1.0)):
        lams = np.ones(4)
        lams[i] = lam
        with np.errstate(divide="ignore"):
            f_cmd = f_need / lams
        assert (f_cmd[i] > AF.f_max) == (lam < bound)


@pytest.mark.parametrize("lam,holds", [(0.45, False), (0.55, True)])
def test_fault_bound_dynamic(lam, holds):
    """With the fault-aware command sat(Lambda^-1 B^-1 u) the vehicle hovers with zero
    derivative above the bound; below it the saturated motor leaves a torque."""
    mix = Mixer(AF.l, AF.d)
    quad = Quadrotor(AF)
    quad.set_state(pos_nwu=(0.0, 0.0, 20.0))
    quad.set_lambda(2, lam)
    lams = (1.0, lam, 1.0, 1.0)
    f_cmd = mix.saturate([f / l for f, l in zip(mix.allocate(AF.m * AF.g, 0, 0, 0), lams)],
                         AF.f_max)
    quad.step(f_cmd, 0.001)
    quad.set_state(pos_nwu=(0.0, 0.0, 20.0), f_rotor=quad.f_actual)
    k = np.array(quad.derivative())
    if holds:
        assert np.abs(k).max() < 1e-12
    else:
        assert abs(k[12]) > 0.1 and abs(k[10]) > 0.1  # yaw and roll accelerations


def test_propulsion_is_generated_from_the_motor_table():
    """The physics' thrust and moments are text generated from MOTORS (the paper's eq.
    48/49 for the "+" table), and B of the mixer comes from the same rows."""
    assert propulsion_source(0.255, 0.0024) == (
        "f1 + f2 + f3 + f4", "(0.255) * (f4 - f2)", "(0.255) * (f3 - f1)",
        "(0.0024) * (f1 - f2 + f3 - f4)")
    assert Mixer.from_airframe(AF).B == b_matrix(AF.l, AF.d) == Mixer(AF.l, AF.d).B
