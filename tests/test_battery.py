"""Battery model: voltage curve, thrust -> current, charge counting, param following."""
import math

import pytest

from sitl import paramdefs
from sitl.battery import (CHARGE_CRITICAL, CHARGE_EMERGENCY, CHARGE_LOW, CHARGE_OK, Battery,
                          ocv_fraction)
from sitl.config import validate
from sitl.params import ParamStore

HOVER = 0.5 * 9.81  # [N] total thrust at hover for the Table 1 vehicle


def hover_f(scale=1.0):
    return (scale * HOVER / 4,) * 4


def test_ocv_curve_monotone_with_endpoints():
    us = [ocv_fraction(i / 100) for i in range(101)]
    assert us[0] == 0.0 and us[-1] == 1.0
    assert all(b > a for a, b in zip(us, us[1:]))
    assert ocv_fraction(-1) == 0.0 and ocv_fraction(2) == 1.0


def test_full_pack_voltage_at_rest():
    b = Battery(n_cells=4, v_charged=4.2, v_empty=3.5, r_internal=0.0, hover_thrust=HOVER)
    b.step((0.0,) * 4, 0.001)
    assert b.voltage == pytest.approx(16.8)
    assert b.current == pytest.approx(b.idle_current)


def test_hover_current_matches_bat1_i_hover_at_mid_voltage():
    # u(0.15) = 0.5: the open-circuit voltage is the calibration voltage n (vc + ve) / 2
    b = Battery(n_cells=4, v_charged=4.2, v_empty=3.5, i_hover=8.0, r_internal=0.0,
                hover_thrust=HOVER, soc_start=0.15)
    b.step(hover_f(), 1e-3)
    assert b.voltage == pytest.approx(4 * 3.85)
    assert b.current == pytest.approx(8.0, rel=1e-6)


def test_motor_current_grows_with_thrust_to_the_1_5():
    b = Battery(r_internal=0.0, hover_thrust=HOVER, idle_current=0.0, soc_start=0.15)
    b.step(hover_f(1.0), 1e-3)
    i1 = b.current
    b.step(hover_f(2.0), 1e-3)
    assert b.current / i1 == pytest.approx(2 ** 1.5, rel=1e-3)


def test_charge_counting_and_clamp():
    b = Battery(capacity_mah=1000.0, r_internal=0.0, hover_thrust=HOVER, idle_current=2.0,
                i_hover=2.0)  # motors draw nothing extra: constant 2 A
    for _ in range(1800):
        b.step((0.0,) * 4, 1.0)
    assert b.consumed_mah == pytest.approx(1000.0)
    assert b.remaining == pytest.approx(0.0, abs=1e-9)
    b.step((0.0,) * 4, 100.0)
    assert b.remaining == 0.0
    assert b.energy_j > 0


def test_voltage_sags_under_load_and_drops_with_charge():
    b = Battery(r_internal=0.01, hover_thrust=HOVER)
    b.step((0.0,) * 4, 1e-3)
    v_rest = b.voltage
    b.step(hover_f(2.0), 1e-3)
    assert b.voltage < v_rest
    v_full_load = b.voltage
    b.consumed_mah = 0.8 * b.capacity_mah
    b.step(hover_f(2.0), 1e-3)
    assert b.voltage < v_full_load


def test_capacity_change_keeps_used_charge():
    b = Battery(capacity_mah=1000.0, hover_thrust=HOVER)
    b.consumed_mah = 100.0
    b.set_params(capacity_mah=200.0)
    assert b.remaining == pytest.approx(0.5)


def test_time_remaining_and_charge_state():
    b = Battery(capacity_mah=1000.0, r_internal=0.0, hover_thrust=HOVER, idle_current=1.0,
                i_hover=1.0)
    assert b.time_remaining == 0.0
    for _ in range(600):
        b.step((0.0,) * 4, 0.1)  # 60 s at 1 A: the average has settled
    assert b.time_remaining == pytest.approx(b.remaining * 3600.0, rel=0.01)
    for soc, want in ((0.5, CHARGE_OK), (0.1, CHARGE_LOW), (0.06, CHARGE_CRITICAL),
                      (0.01, CHARGE_EMERGENCY)):
        b.consumed_mah = (1 - soc) * 1000.0
        b.step((0.0,) * 4, 0.0)
        assert b.charge_state(0.15, 0.07, 0.05) == want


def test_from_config_follows_params():
    cfg = validate({"battery": {"soc_start": 0.9}, "params": {"BAT1_CAPACITY": 2000.0}}, "t.yaml")
    store = ParamStore(paramdefs.ALL)
    store.update(cfg.params.items())
    b = Battery.from_config(cfg, store)
    assert b.capacity_mah == 2000.0 and b.remaining == pytest.approx(0.9)
    assert b.hover_thrust == pytest.approx(cfg["vehicle.mass"] * cfg["vehicle.g"])
    b.consumed_mah = 200.0
    assert store.set("BAT1_CAPACITY", 1000.0) is None
    assert b.remaining == pytest.approx(0.7)
    assert store.set("BAT1_N_CELLS", 3) is None
    b.step((0.0,) * 4, 0.0)
    assert b.n_cells == 3 and b.voltage < 3 * 4.2 + 1e-9
    assert not math.isnan(b.voltage)
