"""The fused RK4 step (derivative written into each stage, constants as literals) is
bit-identical to the unfused one, and is used where it applies."""
import random

from sitl.config import load_config
from sitl.model import rk4
from sitl.model.airframe import Airframe
from sitl.model.physics import Quadrotor


def _random_args(rng):
    q = [rng.uniform(-1, 1) for _ in range(4)]
    n = sum(c * c for c in q) ** 0.5
    s = tuple([rng.uniform(-50, 50) for _ in range(3)] + [c / n for c in q]
              + [rng.uniform(-5, 5) for _ in range(3)] + [rng.uniform(-4, 4) for _ in range(3)])
    a = [rng.uniform(0, 1200) for _ in range(4)]
    w = [rng.uniform(0, 1200) for _ in range(4)]
    k = [rng.uniform(0, 1e-5) for _ in range(4)]
    return (s, rng.choice((0.001, 0.0005, 0.004)), rng.choice((0.02, 0.005, 0.05)), *a, *w, *k)


def test_fused_step_is_bit_identical_to_the_unfused_step():
    rng = random.Random(5)
    for af in (Airframe.from_config(load_config()),
               Airframe(k_t=0.3, k_r=0.02, ixx=0.03, iyy=0.01, m=2.5, l=0.4)):
        fused, plain = rk4.make_fused_step(af), rk4.make_full_step(af)
        assert fused is not None
        for _ in range(2000):
            args = _random_args(rng)
            assert fused(*args) == plain(*args)


def test_fused_step_only_for_principal_axes():
    af = Airframe(r_g=(0.0, 0.0, -0.02))
    assert rk4.make_fused_step(af) is None
    assert rk4.make_fused_step(Airframe(ixz=1e-4)) is None
    q = Quadrotor(af)     # still steps, through the general form
    q.set_state(pos_nwu=(0.0, 0.0, 5.0), f_rotor=(q.m * q.g / 4,) * 4)
    q.step((q.m * q.g / 4,) * 4, 0.001)
    assert q.pos_nwu[2] > 4.9
