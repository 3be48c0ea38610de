"""The batched numpy path matches the single-vehicle model step for step."""
import dataclasses
import math

import numpy as np
import pytest

from sitl.model.airframe import Airframe
from sitl.model.batch import QuadrotorBatch
from sitl.model.physics import Quadrotor, euler_to_quat


@pytest.mark.parametrize("rotor,integrator", [(True, "rk4"), (False, "rk4"), (True, "rk2"),
                                              (False, "rk2")])
def test_batch_equals_scalar(rotor, integrator):
    af = dataclasses.replace(Airframe(), rotor_model=rotor, r_g=(0.01, 0.0, -0.02), ixy=1e-4)
    n = 6
    rng = np.random.default_rng(3)
    batch = QuadrotorBatch(af, n, integrator)
    singles = [Quadrotor(af, integrator) for _ in range(n)]
    hover = af.m * af.g / 4
    # vehicles 0-3 airborne with different attitudes, 4-5 on the ground
    for i, q in enumerate(singles):
        if i < 4:
            q.set_state(pos_nwu=(i, -i, 3.0 + i), quat=euler_to_quat(*rng.uniform(-0.3, 0.3, 3)),
                        v_b=tuple(rng.uniform(-1, 1, 3)), omega_b=tuple(rng.uniform(-1, 1, 3)),
                        f_rotor=(hover,) * 4)
        batch.s[:, i] = q.state_vector()
        batch.rotor_speed[:, i] = q.rotor_speed
        batch.on_ground[i] = q.on_ground
    lam = [(1, 1, 1, 1), (0.5, 1, 1, 1), (1, 0, 1, 1), (1, 1, 0.7, 0.9), (1, 1, 1, 1), (1, 1, 1, 0)]
    for i, ls in enumerate(lam):
        for j, l in enumerate(ls):
            singles[i].set_lambda(j + 1, l)
    batch.lam[:] = np.array(lam).T
    lifted = False
    for k in range(2000):
        t = k * 1e-3
        cmd = np.empty((4, n))
        for i in range(n):
            up = 1.6 if i == 5 and t > 0.5 else (0.9 if i == 4 else 1.0)
            cmd[:, i] = [hover * up * (1 + 0.05 * math.sin(7 * t + i + j)) for j in range(4)]
        batch.step(cmd, 1e-3)
        for i, q in enumerate(singles):
            q.step(tuple(cmd[:, i]), 1e-3)
        lifted = lifted or not batch.on_ground[5]
    for i, q in enumerate(singles):
        assert np.allclose(batch.s[:, i], q.state_vector(), rtol=1e-9, atol=1e-9), i
        assert np.allclose(batch.f_actual[:, i], q.f_actual, rtol=1e-12, atol=1e-12)
        assert batch.on_ground[i] == q.on_ground
        assert batch.touchdown_speed[i] == pytest.approx(q.touchdown_speed, abs=1e-9)
    # the scenario covered landing, holding and lift-off
    assert batch.on_ground.any() and not batch.on_ground.all()
    assert batch.touchdown_speed.max() > 0.5
    assert lifted
