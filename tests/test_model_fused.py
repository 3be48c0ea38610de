"""The fused steps (generated from the model's equations: derivative written into each
stage, constants as literals), RK4 and the midpoint rule RK2, are bit-identical to the same
method applied plainly to the reference derivative compiled from the same equations, for
every airframe, both models, rotor and direct thrust, still air and wind; they agree with
the method on the full system with the rotor states to rounding; and the models step with
the integrator they are given (``physics.integrator``)."""
import math
import random

import numpy as np
import pytest

from sitl.config import load_config
from sitl.model import rk4
from sitl.model.airframe import Airframe
from sitl.model.batch import reference_step, rotor_stages
from sitl.model.dynamics import compile_deriv, compile_propulsion, full_equations
from sitl.model.dynamics import simplified_equations
from sitl.model.physics import Quadrotor
from sitl.model.simplified import SimplifiedQuadrotor
from sitl.vehicle import Vehicle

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
    return s, rng.choice((0.001, 0.0005, 0.002, 0.004)), rng.choice((0.02, 0.005, 0.05)), a, w, k


def _check(eq, rng, n=1000, method="rk4"):
    fused = rk4.make_step(eq, True, method)
    direct, ref = rk4.make_step(eq, False, method), reference_step(eq, method)
    prop = compile_propulsion(eq)
    stages = len(rk4.METHODS[method].stages)
    for _ in range(n):
        s, h, tau, a, w, k = _random_args(rng, eq.state[3] == "xd")
        wind = tuple(rng.uniform(-15, 15) for _ in eq.inputs)
        rotors, a_end = rotor_stages(h / tau, np.array(a), np.array(w), method)
        assert len(rotors) == stages
        props = [prop(*(np.array(k) * b * b)) for b in rotors]
        s_new, a_new = fused(s, h, tau, *a, *w, *k, *wind)
        assert s_new == tuple(ref(np.array(s), h, props, wind))
        assert a_new == tuple(a_end)
        f = [ki * 1e6 for ki in k]   # [N] direct thrusts
        assert direct(s, h, *f, *wind) == tuple(ref(np.array(s), h, [prop(*f)] * stages, wind))


@pytest.mark.parametrize("method", rk4.INTEGRATORS)
@pytest.mark.parametrize("wind", [False, True])
def test_fused_step_is_bit_identical_to_the_reference_full(method, wind):
    rng = random.Random(5)
    for af in AIRFRAMES:
        _check(full_equations(af, wind=wind), rng, 600, method)


@pytest.mark.parametrize("method", rk4.INTEGRATORS)
@pytest.mark.parametrize("wind", [False, True])
def test_fused_step_is_bit_identical_to_the_reference_simplified(method, wind):
    rng = random.Random(6)
    for af in AIRFRAMES[:2]:
        _check(simplified_equations(af, wind=wind), rng, 400, method)


def _augmented(eq, method):
    """The method applied plainly, stage by stage, to the full system: the rigid body and
    the four rotor speeds (a_dot = (w - a) / tau) in one state vector."""
    D, prop = compile_deriv(eq), compile_propulsion(eq)
    lo = len(eq.state) - len(eq.args)

    def rates(y, w, k, tau):
        s, a = y[:-4], y[-4:]
        return np.array([*D(*s[lo:], *prop(*(k * a * a)))] + list((w - a) / tau))

    def step(s, h, tau, a, w, k):
        y, w, k = np.array([*s, *a]), np.array(w), np.array(k)
        k1 = rates(y, w, k, tau)
        k2 = rates(y + 0.5 * h * k1, w, k, tau)
        if method == "rk2":
            return y + h * k2
        k3 = rates(y + 0.5 * h * k2, w, k, tau)
        k4 = rates(y + h * k3, w, k, tau)
        return y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return step


@pytest.mark.parametrize("method", rk4.INTEGRATORS)
def test_closed_form_rotor_stages_are_the_method_on_the_rotor_states(method):
    """The rotor factors are the method on the rotor ODE, evaluated once instead of stage
    by stage: the same numbers up to rounding (the post-step renormalisation left out)."""
    rng = random.Random(7)
    eq = full_equations(AIRFRAMES[2])
    fused, plain = rk4.make_step(eq, True, method), _augmented(eq, method)
    worst = 0.0
    for _ in range(500):
        s, h, tau, a, w, k = _random_args(rng, False)
        s_new, a_new = fused(s, h, tau, *a, *w, *k)
        y = plain(s, h, tau, a, w, k)
        n = math.sqrt(sum(c * c for c in y[3:7]))
        y[3:7] /= n
        for got, want in zip((*s_new, *a_new), y):
            worst = max(worst, abs(got - want) / max(1.0, abs(want)))
    assert worst < 1e-12, worst


def test_the_models_step_with_the_fused_step_of_their_integrator():
    for cls, eqs in ((Quadrotor, full_equations), (SimplifiedQuadrotor, simplified_equations)):
        for af in AIRFRAMES:
            for method in rk4.INTEGRATORS:
                q = cls(af, integrator=method) if method != "rk4" else cls(af)
                assert q.integrator == method
                assert q._step_rotor is rk4.make_step(eqs(af), rotor=True, method=method)
                assert q._step_direct is rk4.make_step(eqs(af), rotor=False, method=method)
                eqw = eqs(af, wind=True)
                assert q._windy[:2] == (rk4.make_step(eqw, True, method),
                                        rk4.make_step(eqw, False, method))
    assert Quadrotor(AIRFRAMES[0])._step_rotor is rk4.make_step(full_equations(AIRFRAMES[0]))
    with pytest.raises(ValueError):
        Quadrotor(AIRFRAMES[0], integrator="euler")
    af = Airframe(r_g=(0.0, 0.0, -0.02))
    q = Quadrotor(af)     # a CG offset steps through the same generated code
    q.set_state(pos_nwu=(0.0, 0.0, 5.0), f_rotor=(q.m * q.g / 4,) * 4)
    q.step((q.m * q.g / 4,) * 4, 0.001)
    assert q.pos_nwu[2] > 4.9


def _checked(model, method):
    """Wrap the model's still-air rotor step: every call is also stepped by the plain
    reference of ``method`` and must agree bit for bit."""
    eq, fused = model.equations(model.af), model._step_rotor
    ref, prop = reference_step(eq, method), compile_propulsion(eq)
    calls = []

    def step(s, h, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4):
        out = fused(s, h, tau, a1, a2, a3, a4, w1, w2, w3, w4, k1, k2, k3, k4)
        rotors, a_end = rotor_stages(h / tau, np.array((a1, a2, a3, a4)),
                                     np.array((w1, w2, w3, w4)), method)
        k = np.array((k1, k2, k3, k4))
        assert out[0] == tuple(ref(np.array(s), h, [prop(*(k * b * b)) for b in rotors]))
        assert out[1] == tuple(a_end)
        calls.append(1)
        return out
    model._step_rotor = step
    return calls


def _flight(method, check):
    v = Vehicle(load_config(overrides={"physics": {"integrator": method}}))
    assert v.model.integrator == method
    calls = _checked(v.model, method) if check else []
    v.commander.arm()
    v.commander.takeoff(3.0)
    out = []
    for k in range(1500):    # 6 s at 250 Hz: spin-up, lift-off, climb
        v.tick()
        if k % 50 == 0:
            out.append((v.state.pos_ned, v.state.q_frd_ned))
    return out, calls


@pytest.mark.parametrize("method", rk4.INTEGRATORS)
def test_a_flight_steps_exactly_with_the_plain_method(method):
    """``physics.integrator: rk4`` flies plain RK4 of the reference derivative at every
    step (the trajectory of before the key existed); rk2 the plain midpoint rule."""
    traj, calls = _flight(method, check=True)
    assert len(calls) > 500 and -traj[-1][0][2] > 1.0   # it flew, checked at every step
    assert traj == _flight(method, check=False)[0]      # the check changed nothing


def test_rk2_flies_close_to_rk4_but_not_identically():
    rk4_traj, rk2_traj = _flight("rk4", False)[0], _flight("rk2", False)[0]
    assert rk4_traj != rk2_traj
    dp = max(math.dist(a[0], b[0]) for a, b in zip(rk4_traj, rk2_traj))
    assert dp < 1e-3, dp   # [m] issue 17's bound (0.25 mm at 250 Hz)
