"""The fused RK4 step (generated from the model's equations: derivative written into each
stage, constants as literals) is bit-identical to plain RK4 of the reference derivative
compiled from the same equations, for every airframe and both models, and is used."""
import random

import numpy as np

from sitl.config import load_config
from sitl.model import rk4
from sitl.model.airframe import Airframe
from sitl.model.batch import reference_step, rotor_stages
from sitl.model.dynamics import compile_propulsion, full_equations, simplified_equations
from sitl.model.physics import Quadrotor
from sitl.model.simplified import SimplifiedQuadrotor

AIRFRAMES = (Airframe.from_config(load_config()),
             Airframe(k_t=0.3, k_r=0.02, ixx=0.03, iyy=0.01, m=2.5, l=0.4),
             Airframe(r_g=(0.01, -0.02, 0.03), ixy=1e-4, ixz=-2e-4, iyz=5e-5),
             Airframe(r_g=(0.0, 0.0, -0.02)))


def _random_args(rng, simplified):
    pos = [rng.uniform(-50, 50) for _ in range(3)]
    vel = [rng.uniform(-5, 5) for _ in range(3)]
    rate = [rng.uniform(-4, 4) for _ in range(3)]
    if simplified:
        s = tuple(pos + vel + [rng.uniform(-1.4, 1.4) for _ in range(3)] + rate)
    else:
        q = [rng.uniform(-1, 1) for _ in range(4)]
        n = sum(c * c for c in q) ** 0.5
        s = tuple(pos + [c / n for c in q] + vel + rate)
    a = [rng.uniform(0, 1200) for _ in range(4)]
    w = [rng.uniform(0, 1200) for _ in range(4)]
    k = [rng.uniform(0, 1e-5) for _ in range(4)]
    return s, rng.choice((0.001, 0.0005, 0.004)), rng.choice((0.02, 0.005, 0.05)), a, w, k


def _check(eq, rng, n=1000):
    fused, direct, ref = rk4.make_step(eq, True), rk4.make_step(eq, False), reference_step(eq)
    prop = compile_propulsion(eq)
    for _ in range(n):
        s, h, tau, a, w, k = _random_args(rng, eq.state[3] == "xd")
        stages, a_end = rotor_stages(h / tau, np.array(a), np.array(w))
        props = [prop(*(np.array(k) * b * b)) for b in stages]
        s_new, a_new = fused(s, h, tau, *a, *w, *k)
        assert s_new == tuple(ref(np.array(s), h, props))
        assert a_new == tuple(a_end)
        f = [ki * 1e6 for ki in k]   # [N] direct thrusts
        assert direct(s, h, *f) == tuple(ref(np.array(s), h, [prop(*f)] * 4))


def test_fused_step_is_bit_identical_to_reference_rk4_full():
    rng = random.Random(5)
    for af in AIRFRAMES:
        _check(full_equations(af), rng)


def test_fused_step_is_bit_identical_to_reference_rk4_simplified():
    rng = random.Random(6)
    for af in AIRFRAMES[:2]:
        _check(simplified_equations(af), rng, 500)


def test_the_models_step_with_the_fused_step():
    for cls, eqs in ((Quadrotor, full_equations), (SimplifiedQuadrotor, simplified_equations)):
        for af in AIRFRAMES:
            q = cls(af)
            assert q._step_rotor is rk4.make_step(eqs(af), rotor=True)
            assert q._step_direct is rk4.make_step(eqs(af), rotor=False)
    af = Airframe(r_g=(0.0, 0.0, -0.02))
    q = Quadrotor(af)     # a CG offset steps through the same generated code
    q.set_state(pos_nwu=(0.0, 0.0, 5.0), f_rotor=(q.m * q.g / 4,) * 4)
    q.step((q.m * q.g / 4,) * 4, 0.001)
    assert q.pos_nwu[2] > 4.9
