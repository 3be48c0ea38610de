"""Unit tests of the control pieces: allocation (B^-1 and priority saturation), attitude
error and thrust -> attitude, rate PID anti-windup, and the import rule."""
import dataclasses
import math
import pathlib
import random

import pytest

from sitl import paramdefs
from sitl.control.allocation import SAT_YAW_NEG, SAT_YAW_POS, Allocator
from sitl.control.attitude import (AttitudeController, quat_from_euler, thrust_to_attitude,
                                   yaw_of)
from sitl.control.controller import Controller, attitude_gains, rate_gains
from sitl.control.position import PositionController
from sitl.control.rate import RateController
from sitl.model.airframe import Airframe
from sitl.model.frames import torque_frd_to_flu
from sitl.model.mixer import Mixer
from sitl.params import ParamStore
from tests.import_rules import imported_modules

L, D, FMAX = 0.255, 2.4e-3, 2.4525
PARAMS = ParamStore(paramdefs.ALL)     # the declared defaults: the gains a vehicle flies with


def _alloc():
    return Allocator(Mixer(L, D), FMAX, L, D), Mixer(L, D)


def test_unsaturated_allocation_is_b_inverse():
    a, mix = _alloc()
    rnd = random.Random(1)
    for _ in range(200):
        u = 4.9 + rnd.uniform(-0.5, 0.5)
        t = (rnd.uniform(-0.05, 0.05), rnd.uniform(-0.05, 0.05), rnd.uniform(-1e-3, 1e-3))
        f = a.allocate(u, *t)
        back = mix.forward(*f)
        want = (u, *torque_frd_to_flu(*t))
        assert all(abs(x - y) < 1e-12 for x, y in zip(back, want))
        assert a.sat == 0 and a.yaw_scale == 1.0


def test_saturation_priorities_and_bounds():
    a, mix = _alloc()
    rnd = random.Random(2)
    for _ in range(2000):
        u = rnd.uniform(0.0, 12.0)
        t = (rnd.uniform(-1, 1), rnd.uniform(-1, 1), rnd.uniform(-0.03, 0.03))
        f = a.allocate(u, *t)
        assert all(0.0 <= x <= FMAX for x in f)
        uf, tp, tq, tr = mix.forward(*f)
        wp, wq, wr = torque_frd_to_flu(*t)
        # roll/pitch direction kept (scaled, never rotated)
        assert abs(tp * wq - tq * wp) < 1e-9
        assert tp * wp >= -1e-12 and tq * wq >= -1e-12
        assert tr * wr >= -1e-15 and abs(tr) <= abs(wr) + 1e-15   # yaw only ever cut


def test_yaw_is_sacrificed_before_collective():
    a, mix = _alloc()
    # hover collective plus a yaw demand beyond what the motors can give at that collective
    f = a.allocate(4.905, 0.0, 0.0, 0.02)
    uf, tp, tq, tr = mix.forward(*f)
    assert abs(uf - 4.905) < 1e-9            # collective kept
    assert a.yaw_scale < 1.0 and a.sat & (SAT_YAW_POS | SAT_YAW_NEG)
    # collective yields to roll: a full roll demand at high collective
    f = a.allocate(9.0, 0.6, 0.0, 0.0)
    uf, tp, tq, tr = mix.forward(*f)
    assert abs(tp - 0.6) < 1e-9 and uf < 9.0


def test_thrust_to_attitude():
    for yaw in (0.0, 1.0, -2.5):
        w, x, y, z, n = thrust_to_attitude(0.0, 0.0, -4.9, yaw)
        assert abs(n - 4.9) < 1e-12 and abs(yaw_of(w, x, y, z) - yaw) < 1e-9
    # thrust tilted north: nose down (negative pitch), body z opposite to thrust
    w, x, y, z, n = thrust_to_attitude(1.0, 0.0, -4.9, 0.0)
    bz = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
    assert abs(bz[0] * n + 1.0) < 1e-9 and abs(bz[2] * n - 4.9) < 1e-9
    pitch = math.asin(-2 * (x * z - w * y))
    assert pitch < 0


def test_attitude_error_signs_and_zero():
    a = AttitudeController(attitude_gains(PARAMS))
    assert a.kp_yaw == PARAMS["MC_YAW_P"]
    q = quat_from_euler(0.0, 0.0, 0.3)
    assert all(abs(r) < 1e-12 for r in a.update(*q, *q))
    p, qq, r = a.update(*quat_from_euler(0, 0, 0), *quat_from_euler(0.1, 0, 0))
    assert p > 0 and abs(qq) < 1e-9 and abs(r) < 1e-9
    p, qq, r = a.update(*quat_from_euler(0, 0, 0), *quat_from_euler(0, 0, 0.2))
    assert r > 0 and abs(p) < 1e-9
    # tilt priority: with a combined error, the yaw part is weighted down (yaw_w < 1)
    p, qq, r = a.update(*quat_from_euler(0, 0, 0), *quat_from_euler(0.2, 0, 0.2))
    assert r / 0.2 < a.kp_yaw and p > 0


def test_rate_pid_integrates_and_stops_when_saturated():
    rc = RateController(dataclasses.replace(rate_gains(PARAMS), ki=(1.0, 1.0, 1.0),
                                            ilim=(0.3, 0.3, 0.3)))
    for _ in range(100):
        rc.update(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001, 0, True)
    assert abs(rc.i0 - 0.1 * (1 - 1 / math.radians(400) ** 2)) < 1e-9   # PX4 fade at large errors
    i = rc.i0
    rc.update(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001, 1, True)     # roll saturated positive
    assert rc.i0 == i
    for _ in range(10000):
        rc.update(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001, 0, True)
    assert rc.i0 == 0.3                                          # integrator limit
    rc.update(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001, 0, False)    # landed: no integration
    assert rc.i0 == 0.3


def test_gains_come_from_the_declarations_only():
    """Every gain and limit a part holds is its parameter's declared value; a part built
    without gains refuses (no numbers of its own)."""
    p = ParamStore(paramdefs.ALL)
    af = Airframe()
    ctl = Controller(af, Mixer(af.l, af.d), p, 0.001, 0.02, 4, 1)
    assert ctl.att.kp_yaw == p["MC_YAW_P"] == 3.0
    assert ctl.att.rate_max == tuple(math.radians(p[f"MC_{a}RATE_MAX"])
                                     for a in ("ROLL", "PITCH", "YAW"))
    assert ctl.rate.gains.ilim == (p["MC_RR_INT_LIM"], p["MC_PR_INT_LIM"], p["MC_YR_INT_LIM"])
    assert ctl.rate.gains.kp == tuple(p[f"MC_{a}RATE_P"] for a in ("ROLL", "PITCH", "YAW"))
    pos = ctl.pos
    assert (pos.kp_xy, pos.kp_z, pos.kv_xy, pos.kv_z) == (
        p["MPC_XY_P"], p["MPC_Z_P"],
        (p["MPC_XY_VEL_P_ACC"], p["MPC_XY_VEL_I_ACC"], p["MPC_XY_VEL_D_ACC"]),
        (p["MPC_Z_VEL_P_ACC"], p["MPC_Z_VEL_I_ACC"], p["MPC_Z_VEL_D_ACC"]))
    assert (pos.vmax_xy, pos.vmax_up, pos.vmax_dn) == (
        p["MPC_XY_VEL_MAX"], p["MPC_Z_VEL_MAX_UP"], p["MPC_Z_VEL_MAX_DN"])
    assert pos.thr_min == p["MPC_THR_MIN"] * 4.0 * af.f_max
    assert pos.adaptive.c1 == p["CTL_ALT_C1"] and pos.adaptive.theta_max == p["CTL_ALT_TH_MAX"]
    # a change reaches the part through the Controller, the one reader of parameters
    assert p.set("MC_YAW_P", 2.5) is None and ctl.att.kp_yaw == 2.5
    assert p.set("MC_YR_INT_LIM", 0.2) is None and ctl.rate.gains.ilim[2] == 0.2
    for part in (RateController, AttitudeController):
        with pytest.raises(TypeError):
            part()
    with pytest.raises(TypeError):
        PositionController(af.m, af.g, 4.0 * af.f_max, af.k_t)


def test_core_modules_import_no_io_libraries():
    root = pathlib.Path(__file__).resolve().parent.parent / "sitl"
    files = [*(root / "control").glob("*.py"), *(root / "commander").glob("*.py"),
             *(root / "mission").glob("*.py"), root / "vehicle.py"]
    assert len(files) > 10
    for f in files:
        for n in imported_modules(f):
            assert n.split(".")[0] not in ("asyncio", "pymavlink", "zenoh"), f"{f}: {n}"
