"""Flight performance of the default vehicle (no wind), in sim time: takeoff, hover,
goto, yaw, landing. The numbers are the acceptance criteria of the control issue."""
import math

from sitl.api import LandedState, Mode
from tests.flight_helpers import (hover_at, make_vehicle, run_for, takeoff_figures, tilt,
                                  wait_until)


def test_takeoff_to_10m_overshoot_and_settling():
    v = make_vehicle()
    overshoot, settle = takeoff_figures(v)
    print(f"takeoff: overshoot {overshoot:.3f} m, within 0.2 m from {settle:.2f} s")
    assert overshoot < 0.5
    assert settle <= 8.0
    assert v.commander.mode == Mode.HOLD
    assert v.commander.landed_state == LandedState.IN_AIR


def test_landed_state_takeoff_then_in_air():
    v = make_vehicle()
    run_for(v, 0.5)
    assert v.commander.landed_state == LandedState.ON_GROUND
    v.commander.arm()
    v.commander.takeoff(5.0)
    wait_until(v, lambda v: v.commander.landed_state == LandedState.TAKEOFF, 3.0)
    wait_until(v, lambda v: v.commander.landed_state == LandedState.IN_AIR, 10.0)
    assert -v.state.pos_ned[2] > 4.0


def test_hover_rms():
    v = hover_at(10.0)
    x0, y0, _ = 0.0, 0.0, -10.0
    sq_h, sq_v, n = 0.0, 0.0, 0

    def acc(v):
        nonlocal sq_h, sq_v, n
        x, y, z = v.state.pos_ned
        sq_h += (x - x0) ** 2 + (y - y0) ** 2
        sq_v += (z + 10.0) ** 2
        n += 1
    run_for(v, 10.0, acc)
    rms_h, rms_v = math.sqrt(sq_h / n), math.sqrt(sq_v / n)
    print(f"hover: RMS horizontal {rms_h * 100:.2f} cm, vertical {rms_v * 100:.2f} cm")
    assert rms_h < 0.05 and rms_v < 0.05


def test_goto_20m_north():
    v = hover_at(10.0)
    tilt_max = math.radians(v.params["MPC_TILTMAX_AIR"])
    assert v.commander.goto(20.0, 0.0, -10.0).ok
    trace = []
    run_for(v, 14.0, lambda v: trace.append((v.t_us, v.state.pos_ned[0], tilt(v))))
    t0 = trace[0][0]
    t_in = next(t for t, n, _ in trace if abs(n - 20.0) < 1.0)
    overshoot = max(n for _, n, _ in trace) - 20.0
    worst_tilt = max(a for _, _, a in trace)
    print(f"goto: within 1 m at {(t_in - t0) / 1e6:.2f} s, overshoot {overshoot:.3f} m, "
          f"max tilt {math.degrees(worst_tilt):.1f} deg")
    assert (t_in - t0) / 1e6 < 10.0
    assert overshoot < 1.0
    assert worst_tilt <= tilt_max
    assert all(abs(n - 20.0) < 1.0 for t, n, _ in trace if t > t_in)


def test_yaw_to_90deg():
    v = hover_at(10.0)
    assert v.commander.goto(*v.state.pos_ned, math.pi / 2).ok
    trace = []
    run_for(v, 5.0, lambda v: trace.append((v.t_us, math.degrees(v.state.euler[2]))))
    t0 = trace[0][0]
    t_out = max(t for t, y in trace if abs(y - 90.0) > 5.0)
    overshoot = max(y for _, y in trace) - 90.0
    print(f"yaw: within 5 deg from {(t_out - t0) / 1e6:.2f} s, overshoot {overshoot:.2f} deg")
    assert (t_out - t0) / 1e6 < 3.0
    assert overshoot < 5.0


def test_landing_touchdown_and_auto_disarm():
    v = hover_at(10.0, settle=2.0)
    assert v.commander.land().ok
    wait_until(v, lambda v: v.commander.landed_state == LandedState.LANDING, 1.0)
    wait_until(v, lambda v: v.model.on_ground, 40.0)
    t_touch = v.t_us
    speed = v.model.touchdown_speed
    wait_until(v, lambda v: not v.commander.armed, 10.0)
    dt = (v.t_us - t_touch) / 1e6
    print(f"land: touchdown {speed:.2f} m/s, disarmed {dt:.2f} s after touchdown")
    assert 0.0 < speed < 1.0
    assert dt <= v.params["COM_DISARM_LAND"] + 1.0
    assert v.commander.landed_state == LandedState.ON_GROUND
