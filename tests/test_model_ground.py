"""MODEL.md check 11: the kinematic ground clamp, touchdown speed, lift-off."""
import dataclasses
import math

import pytest

from sitl.model.airframe import Airframe
from sitl.model.physics import Quadrotor, euler_to_quat
from sitl.model.simplified import SimplifiedQuadrotor

CASES = [(cls, rotor) for cls in (Quadrotor, SimplifiedQuadrotor) for rotor in (True, False)]
IDS = [f"{c.__name__}-{'rotor' if r else 'direct'}" for c, r in CASES]


def make(cls, rotor, **kw):
    return cls(dataclasses.replace(Airframe(), rotor_model=rotor, **kw))


def snapshot(q):
    return (q.pos_nwu, q.quat, q.v_b, q.omega_b, q.on_ground, q.specific_force_b)


@pytest.mark.parametrize("cls,rotor", CASES, ids=IDS)
def test_landed_state_is_exactly_constant(cls, rotor):
    quad = make(cls, rotor)
    quad.place(2.0, -3.0, 1.0)
    before = snapshot(quad)
    w = quad.m * quad.g
    # below weight, with roll/pitch/yaw differentials: nothing moves, not even by 1 ulp
    for i in range(3000):
        f = 0.24 * w if i < 1500 else 0.0
        quad.step((f * 1.05, f * 0.95, f * 0.9, f * 1.0), 0.001)
        assert snapshot(quad) == before
    assert quad.on_ground and quad.touchdown_speed == 0.0
    assert quad.specific_force_b == pytest.approx((0.0, 0.0, quad.g), abs=1e-15)


@pytest.mark.parametrize("cls,rotor", CASES, ids=IDS)
def test_drop_touchdown_speed_and_never_below_ground(cls, rotor):
    quad = make(cls, rotor, k_t=0.0)
    h0 = 2.0
    quad.set_state(pos_nwu=(1.0, 1.0, h0), quat=euler_to_quat(0.1, -0.05, 0.7))
    assert not quad.on_ground
    z_min = math.inf
    for _ in range(1500):
        quad.step((0.0,) * 4, 0.001)
        z_min = min(z_min, quad.pos_nwu[2])
    assert z_min == 0.0
    assert quad.on_ground
    # free fall: sqrt(2 g h), measured at the end of the step that crossed z = 0
    v_free = math.sqrt(2 * quad.g * h0)
    assert v_free <= quad.touchdown_speed <= v_free + quad.g * 0.001
    # level at rest, heading and x, y kept
    phi, theta, psi = quad.euler
    assert phi == 0.0 and theta == 0.0 and psi == pytest.approx(0.7, abs=1e-9)
    assert quad.v_b == (0.0, 0.0, 0.0) and quad.omega_b == (0.0, 0.0, 0.0)
    x, y, z = quad.pos_nwu
    assert z == 0.0 and x == pytest.approx(1.0, abs=1e-12) and y == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("cls,rotor", CASES, ids=IDS)
def test_lift_off_when_thrust_exceeds_weight_and_land_again(cls, rotor):
    quad = make(cls, rotor)
    quad.place(0.0, 0.0, 0.0)
    up = 1.2 * quad.m * quad.g / 4
    for _ in range(1000):
        quad.step((up,) * 4, 0.001)
    assert not quad.on_ground and quad.pos_nwu[2] > 0.1
    assert quad.touchdown_speed == 0.0
    # cut the motors: falls back, a new touchdown is recorded, then it stays put
    for _ in range(3000):
        quad.step((0.0,) * 4, 0.001)
    assert quad.on_ground and quad.touchdown_speed > 1.0
    rest = snapshot(quad)
    quad.step((0.2,) * 4, 0.001)
    assert snapshot(quad) == rest


def test_thrust_just_below_weight_does_not_jitter():
    quad = make(Quadrotor, True)
    quad.place(0.0, 0.0, 0.0)
    f = 0.999 * quad.m * quad.g / 4
    for _ in range(2000):
        quad.step((f,) * 4, 0.001)
        assert quad.pos_nwu == (0.0, 0.0, 0.0) and quad.on_ground
