"""Rotor-loss fault-tolerant mode (CTL_FTC_MODE = 1, sitl/control/ftc.py): the relaxed
hover is an equilibrium of the real plant, the LQR closes a stable loop, and a vehicle
that loses motor 1 in a hover at 20 m spins, holds its place and lands below
SIM_CRASH_SPD. In-process, sim time, no sockets."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.control import ftc_design as fd
from tests.flight_helpers import FlightWatch, hover_at, kinds, make_vehicle, run_for, wait_until


@pytest.fixture(scope="module")
def plant():
    v = make_vehicle()
    return v, fd.airframe_from(v.model.af, v.mixer)


@pytest.mark.parametrize("lost", [1, 2, 3, 4])
def test_relaxed_hover_is_an_equilibrium_of_the_plant(plant, lost):
    v, a = plant
    D = fd.design(a, lost, 0.001)
    p, q, S = D.pqS_bar
    r = D.r_bar
    f = [0.0] * 4
    for i, fi in zip(D.motors, D.f_bar):
        f[i] = fi
    assert f[lost - 1] == 0.0 and abs(sum(f) - S) < 1e-9
    assert all(0.0 < fi < a.f_max for fi in D.f_bar) and D.margin > 0.05
    # the model's own derivative: spinning at omega (FRD -> FLU: q, r change sign) with
    # these thrusts, the body rates stay constant
    v.model.set_state(pos_nwu=(0.0, 0.0, 20.0), omega_b=(p, -q, -r), f_rotor=f)
    k = v.model.derivative()
    assert max(abs(x) for x in k[10:13]) < 1e-9
    # the thrust along the spin axis carries the weight
    n_z = abs(r) / math.sqrt(p * p + q * q + r * r)
    assert abs(S * n_z - a.m * a.g) < 1e-9
    assert 5.0 < abs(r) < 30.0 and D.tilt_bar < math.radians(35.0)


def test_riccati_solution_and_stable_closed_loop(plant):
    _, a = plant
    D = fd.design(a, 1, 0.001)
    for rk, row in zip(D.r_grid[::5], D.rows[::5]):
        pk, qk, _, _, _, tx, ty = row[:7]
        K, A, B, _ = fd.lqr_at(a, rk, pk, qk, tx, ty, 0.001)
        Q = np.diag([fd._Q_W, fd._Q_W, fd._Q_E, fd._Q_E, 0.0, 0.0])
        R = np.diag([fd._R_U, fd._R_U])
        P = fd.dare(A, B, Q, R)
        res = A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) + Q - P
        assert np.max(np.abs(res)) < 1e-6 * np.max(np.abs(P))
        assert np.allclose(np.array(row[7:]).reshape(2, 6), K)
        assert max(abs(np.linalg.eigvals(A - B @ K))) < 1.0


def test_mode_off_leaves_the_cascade_untouched():
    v = make_vehicle()
    assert v.controller.ftc is None                  # the healthy tick never consults it
    assert "update" not in vars(v.controller)        # nothing patched onto the instance
    v.params.set("CTL_FTC_MODE", 1)
    assert v.controller.ftc is not None and v.controller.ftc.mode == 1
    v.params.set("CTL_FTC_MODE", 0)
    assert v.controller.ftc is None and "update" not in vars(v.controller)


def test_motor_loss_at_20m_spins_holds_and_lands():
    v = hover_at(20.0, {"CTL_FTC_MODE": 1})
    x0, y0, z0 = v.state.pos_ned
    v.params.set("SIM_MOT1_LAMBDA", 0.0)
    watch = FlightWatch(v)
    touchdowns = watch.touchdowns

    run_for(v, 8.0, watch)
    spin = abs(v.state.omega_frd[2])
    assert v.controller.ftc_engaged_motor == 1 and v.commander.armed
    assert any("motor 1 lost: spinning" in ev.text for ev in v.events)   # reported, not hidden
    assert 8.0 < spin < 12.0, spin                      # relaxed hover ~9.8 rad/s
    assert watch.tilt < math.radians(35.0), math.degrees(watch.tilt)   # no flip
    assert watch.sink < 1.5, watch.sink
    assert watch.xy < 1.5, watch.xy
    x, y, z = v.state.pos_ned
    assert abs(z - z0) < 0.5 and math.hypot(x - x0, y - y0) < 0.5   # back on the spot
    assert v.commander.land().ok
    wait_until(v, lambda v: (watch(v), not v.commander.armed)[1], 60.0)
    assert touchdowns and max(touchdowns) < v.params["SIM_CRASH_SPD"], touchdowns
    assert max(touchdowns) < 1.2
    assert not kinds(v, "crash")
    x, y, _ = v.state.pos_ned
    assert math.hypot(x - x0, y - y0) < 1.0


def test_without_the_mode_the_same_fault_flips():
    v = hover_at(20.0)
    v.params.set("SIM_MOT1_LAMBDA", 0.0)
    wait_until(v, lambda v: bool(kinds(v, "crash")), 6.0)
