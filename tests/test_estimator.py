"""The onboard estimator (estimator.source: ekf, sitl/sensors/estimator.py): the vehicle
flies on it. Calm-air figures (hover error, estimate vs truth, attitude), GPS WRONG
rejected by the innovation gate then reset after EKF2's timeout, baro off held on the GPS
height, mag off / stuck heading, GPS off dead reckoning then descend and land; truth still
in `state`. The truth default leaves the vehicle's inputs the truth itself."""
import math

import pytest

from sitl import failures as fl
from sitl.api import Mode
from sitl.config import load_config
from sitl.sensors.estimator import RESET_TIMEOUT_S
from sitl.vehicle import Vehicle
from tests.flight_helpers import run_for

pytestmark = pytest.mark.slow     # ~2 min of sim flights in all


def _hover(alt=10.0, settle=15.0, seed=136):
    v = Vehicle(load_config(overrides={"estimator": {"source": "ekf"}}), instance=134, seed=seed)
    v.commander.arm()
    v.commander.takeoff(alt)
    run_for(v, settle)
    assert v.nav is not v.state and v.commander.mode == Mode.HOLD
    return v


def _sample(v, seconds, every=0.02):
    out = []
    for _ in range(int(seconds / every)):
        run_for(v, every)
        out.append((v.state.pos_ned, v.nav.pos_ned, v.state.euler, v.nav.euler))
    return out


def _yaw_err(a, b):
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)


def test_truth_is_the_default():
    v = Vehicle(load_config())
    assert v.nav is v.state


@pytest.mark.parametrize("seed", [136, 1, 2, 6])
def test_calm_air_hover_figures(seed):
    """The issue's figures hold for any noise, not one lucky seed (~8 s each)."""
    v = _hover(seed=seed)
    s = _sample(v, 60.0)
    rms = lambda xs: math.sqrt(sum(xs) / len(xs))   # noqa: E731
    hover = rms([(t[0]) ** 2 + t[1] ** 2 + (t[2] + 10.0) ** 2 for t, _, _, _ in s])
    est = rms([sum((a - b) ** 2 for a, b in zip(t, n)) for t, n, _, _ in s])
    att = max(max(abs(te[0] - ne[0]), abs(te[1] - ne[1]), _yaw_err(te[2], ne[2]))
              for _, _, te, ne in s)
    print(f"hover RMS {hover:.3f} m, estimate-truth RMS {est:.3f} m, "
          f"attitude max {math.degrees(att):.2f} deg")
    assert hover <= 0.3 and est <= 0.3 and math.degrees(att) <= 1.0


def test_gps_wrong_20m_is_rejected_by_the_gate_then_reset():
    v = _hover()
    p0 = v.state.pos_ned
    v.inject_failure(fl.GPS, fl.WRONG, 20.0, duration_s=RESET_TIMEOUT_S - 1.0)
    moved = 0.0
    for _ in range(int((RESET_TIMEOUT_S + 3.0) / 0.05)):
        run_for(v, 0.05)
        moved = max(moved, math.hypot(v.state.pos_ned[0] - p0[0], v.state.pos_ned[1] - p0[1]))
    assert moved < 2.0, moved
    # permanent: rejected for EKF2's reset timeout, then the estimate resets to the GPS
    run_for(v, 10.0)
    v.inject_failure(fl.GPS, fl.WRONG, 20.0)
    run_for(v, RESET_TIMEOUT_S - 1.0)
    assert v.nav.pos_ned[0] - v.state.pos_ned[0] < 3.0          # still dead reckoning
    run_for(v, 2.5)
    assert v.nav.pos_ned[0] - v.state.pos_ned[0] == pytest.approx(20.0, abs=3.0)  # reset


def test_baro_off_altitude_held_on_gps_height():
    v = _hover()
    v.inject_failure(fl.BARO, fl.OFF)
    s = _sample(v, 30.0)
    worst = max(abs(t[2] + 10.0) for t, _, _, _ in s)
    print(f"baro off: worst altitude error {worst:.2f} m")
    assert worst < 1.0


@pytest.mark.parametrize("ftype", [fl.OFF, fl.STUCK])
def test_mag_off_or_stuck_heading_within_10_deg_after_60_s(ftype):
    v = _hover()
    v.inject_failure(fl.MAG, ftype)
    v.goto(5.0, 5.0, -10.0, math.radians(90.0))     # fly, and turn
    run_for(v, 30.0)
    v.goto(0.0, 0.0, -10.0, 0.0)
    run_for(v, 30.0)
    err = math.degrees(_yaw_err(v.state.euler[2], v.nav.euler[2]))
    print(f"mag {fl.TYPE_NAMES[ftype]}: heading error after 60 s {err:.2f} deg")
    assert err < 10.0


def test_gps_off_dead_reckoning_then_descend_and_land_without_crash():
    v = _hover(20.0, 20.0)
    v.inject_failure(fl.GPS, fl.OFF)
    run_for(v, 5.0)
    drift = math.dist(v.state.pos_ned, v.nav.pos_ned)
    assert drift < 3.0, drift                      # dead reckoning (1.98 m at 5 s)
    run_for(v, 1.5)
    assert v.commander.mode == Mode.LAND
    run_for(v, 45.0)
    assert v.state.on_ground and not v.crashed and v.touchdown_speed < 1.0


def test_failsafes_judge_the_estimate_not_the_truth():
    """GF_MAX_HOR_DIST on the estimate, as PX4: a permanent 30 m GPS WRONG is rejected,
    then the estimate resets onto it after EKF2's timeout; the vehicle believes it is
    30 m out (the truth has not moved) and the geofence fires."""
    v = _hover()
    v.params.set("GF_MAX_HOR_DIST", 20.0)
    v.inject_failure(fl.GPS, fl.WRONG, 30.0)
    run_for(v, RESET_TIMEOUT_S - 1.0)
    assert not any(e.kind == "failsafe" and "Geofence" in e.text for e in v.events)
    fired = lambda: any("Geofence horizontal" in e.text for e in v.events)   # noqa: E731
    for _ in range(60):
        run_for(v, 0.05)
        if fired():
            break
    assert fired(), [e.text for e in v.events]
    assert math.hypot(*v.state.pos_ned[:2]) < 20.0             # the truth is inside
    assert math.hypot(*v.nav.pos_ned[:2]) > 20.0               # the belief is not
