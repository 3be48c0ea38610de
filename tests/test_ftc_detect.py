"""Rotor-loss detection from the rate response (CTL_FTC_MODE = 2, sitl/control/ftc_detect.py):
a lost rotor is named within milliseconds, partial losses and ordinary flight never
trigger (and the flight is then bit-identical to CTL_FTC_MODE = 0), and a rotor lost at
20 m is survived. In-process, sim time, no sockets (ground-truth rates: no sensor noise)."""
from __future__ import annotations

import math

import pytest

from tests.flight_helpers import FlightWatch, hover_at, kinds, make_vehicle, run_for, wait_until


@pytest.mark.parametrize("motor", [1, 2])
def test_lost_rotor_is_named_within_milliseconds(motor):
    v = hover_at(20.0, {"CTL_FTC_MODE": 2})
    ftc = v.controller.ftc
    v.params.set(f"SIM_MOT{motor}_LAMBDA", 0.0)
    t0 = v.t_us
    wait_until(v, lambda v: ftc.detected is not None, 0.05)
    lost, t_us = ftc.detected
    assert lost == motor
    assert (t_us - t0) / 1e3 <= 10.0          # [ms] measured: 6 ms
    assert ftc.engaged is not None and ftc.engaged.lost == motor


def _flight(mode: int):
    """Takeoff, goto, lambda_1 = 0.7 then 0.4, cleared, land: (state, detected)."""
    v = make_vehicle({"CTL_FTC_MODE": mode})
    run_for(v, 0.2)
    assert v.commander.arm().ok and v.commander.takeoff(10.0).ok
    run_for(v, 12.0)
    assert v.commander.goto(20.0, 10.0, -10.0).ok
    run_for(v, 10.0)
    v.params.set("SIM_MOT1_LAMBDA", 0.7)
    run_for(v, 4.0)
    v.params.set("SIM_MOT1_LAMBDA", 0.4)
    run_for(v, 4.0)
    v.params.set("SIM_MOT1_LAMBDA", 1.0)
    assert v.commander.land().ok
    wait_until(v, lambda v: not v.commander.armed, 40.0)
    ftc = v.controller.ftc
    return v.model.state_vector(), (ftc.detected if ftc is not None else None)


def test_partial_losses_and_ordinary_flight_do_not_trigger():
    s2, detected = _flight(2)
    assert detected is None
    s0, _ = _flight(0)
    assert s2 == s0          # until it engages, the mode leaves the cascade untouched


def test_detected_motor_loss_at_20m_is_survived():
    v = hover_at(20.0, {"CTL_FTC_MODE": 2})
    x0, y0, z0 = v.state.pos_ned
    v.params.set("SIM_MOT1_LAMBDA", 0.0)
    watch = FlightWatch(v)
    touchdowns = watch.touchdowns

    run_for(v, 8.0, watch)
    assert v.controller.ftc.engaged is not None and not kinds(v, "crash")
    assert watch.tilt < math.radians(45.0), math.degrees(watch.tilt)   # measured ~35 deg
    assert watch.sink < 6.0, watch.sink                                # measured ~4.1 m
    assert watch.xy < 2.0, watch.xy                                    # measured ~1.0 m
    assert v.commander.land().ok
    wait_until(v, lambda v: (watch(v), not v.commander.armed)[1], 60.0)
    assert touchdowns and max(touchdowns) < v.params["SIM_CRASH_SPD"], touchdowns
    assert not kinds(v, "crash")
