"""The issue-3 control figures (tests/test_flight_basic.py) flown on the onboard estimator
(``estimator.source: ekf``, calm air, default noise), measured on the truth, with the
limits relaxed where the estimate's noise shows: hover RMS 5 cm -> 0.3 m horizontal and
0.15 m vertical (the issue's 0.3 m figure), auto-disarm COM_DISARM_LAND + 1 s -> + 2.5 s
(the land detector sees the estimated vertical speed). The other limits are issue 3's."""
import math

import pytest

from sitl.config import load_config
from sitl.vehicle import Vehicle
from tests.flight_helpers import run_for, takeoff_figures, tilt, wait_until

pytestmark = pytest.mark.slow     # ~15 s of CPU per seed


def _vehicle(seed):
    return Vehicle(load_config(overrides={"estimator": {"source": "ekf"}}), instance=75,
                   seed=seed)


def _hover(seed, settle=6.0):
    v = _vehicle(seed)
    run_for(v, 0.2)
    assert v.commander.arm().ok and v.commander.takeoff(10.0).ok
    wait_until(v, lambda v: v.commander.mode.name == "HOLD", 30.0)
    run_for(v, settle)
    return v


@pytest.mark.parametrize("seed", [2, 136])
def test_issue3_control_figures_on_the_estimator(seed):
    v = _vehicle(seed)
    overshoot, settle = takeoff_figures(v)
    assert overshoot < 0.5 and settle <= 8.0, (overshoot, settle)

    v = _hover(seed)
    sq = [0.0, 0.0, 0]

    def acc(v):
        x, y, z = v.state.pos_ned
        sq[0] += x * x + y * y
        sq[1] += (z + 10.0) ** 2
        sq[2] += 1
    run_for(v, 10.0, acc)
    rms_h, rms_v = math.sqrt(sq[0] / sq[2]), math.sqrt(sq[1] / sq[2])
    assert rms_h <= 0.3 and rms_v <= 0.15, (rms_h, rms_v)

    v = _hover(seed)
    assert v.commander.goto(20.0, 0.0, -10.0).ok
    tr = []
    run_for(v, 14.0, lambda v: tr.append((v.t_us, v.state.pos_ned[0], tilt(v))))
    t_in = next(t for t, n, _ in tr if abs(n - 20.0) < 1.0)
    assert (t_in - tr[0][0]) / 1e6 < 10.0
    assert max(n for _, n, _ in tr) - 20.0 < 1.0
    assert max(a for _, _, a in tr) <= math.radians(v.params["MPC_TILTMAX_AIR"])
    assert all(abs(n - 20.0) < 1.0 for t, n, _ in tr if t > t_in)

    v = _hover(seed)
    assert v.commander.goto(*v.nav.pos_ned, math.pi / 2).ok
    tr = []
    run_for(v, 5.0, lambda v: tr.append((v.t_us, math.degrees(v.state.euler[2]))))
    assert (max(t for t, y in tr if abs(y - 90.0) > 5.0) - tr[0][0]) / 1e6 < 3.0
    assert max(y for _, y in tr) - 90.0 < 5.0

    v = _hover(seed, settle=2.0)
    assert v.commander.land().ok
    wait_until(v, lambda v: v.model.on_ground, 40.0)
    t_touch, speed = v.t_us, v.model.touchdown_speed
    wait_until(v, lambda v: not v.commander.armed, 10.0)
    assert 0.0 < speed < 1.0
    assert (v.t_us - t_touch) / 1e6 <= v.params["COM_DISARM_LAND"] + 2.5
