"""The paper's adaptive backstepping altitude law (MODEL.md item 11): theta1_hat converges
to the true collective effectiveness and the altitude error goes to zero; projection
keeps theta1_hat inside [theta_min, theta_max]."""
import dataclasses
import math

from sitl import paramdefs
from sitl.control.adaptive import AdaptiveAltitude
from sitl.control.controller import adaptive_gains
from sitl.params import ParamStore
from tests.flight_helpers import hover_at, run_for


def test_theta_hat_converges_to_collective_effectiveness_in_flight():
    v = hover_at(10.0, params={"CTL_ALT_MODE": 1})
    ad = v.controller.pos.adaptive
    assert abs(ad.theta_hat - 1.0) < 0.01          # healthy vehicle: no drift
    for i in (1, 2, 3, 4):
        v.params.set(f"SIM_MOT{i}_LAMBDA", 0.75)
    dip = []
    run_for(v, 10.0, lambda v: dip.append(v.state.pos_ned[2] + 10.0))
    print(f"adaptive: theta_hat {ad.theta_hat:.4f}, max dip {max(dip):.3f} m, "
          f"final error {dip[-1]:.4f} m")
    assert abs(ad.theta_hat - 0.75) < 0.01
    assert abs(dip[-1]) < 0.01
    assert max(dip) < 0.5
    # and it keeps holding: the error stays at zero
    run_for(v, 2.0)
    assert abs(v.state.pos_ned[2] + 10.0) < 0.01


def test_cascade_mode_does_not_adapt():
    v = hover_at(5.0)
    for i in (1, 2, 3, 4):
        v.params.set(f"SIM_MOT{i}_LAMBDA", 0.75)
    run_for(v, 8.0)
    assert v.controller.pos.adaptive.theta_hat == 1.0   # law not running
    assert abs(v.state.pos_ned[2] + 5.0) < 0.05         # the PID integrator copes too


def _plant_run(theta_true, steps=20000, dt=0.002, rho=0.05):
    """The law on its own against the ideal altitude plant hddot = -g + cos/m theta u1."""
    m, g = 0.5, 9.81
    gains = dataclasses.replace(adaptive_gains(ParamStore(paramdefs.ALL)), rho=rho)
    law = AdaptiveAltitude(m, g, 0.0, gains)
    h, hd = 0.0, 0.0
    for _ in range(steps):
        u1 = law.update(h, hd, 1.0, 0.0, 0.0, 1.0, 0.1, 100.0, dt, True)
        hdd = -g + theta_true * u1 / m
        hd += hdd * dt
        h += hd * dt
    return law, h


def test_law_alone_converges_and_projection_bounds():
    law, h = _plant_run(0.6)
    assert abs(law.theta_hat - 0.6) < 1e-3 and abs(h - 1.0) < 1e-3
    law, h = _plant_run(0.2)                      # below theta_min = 0.3: projected
    assert law.theta_hat == law.theta_min
    assert math.isfinite(h)
