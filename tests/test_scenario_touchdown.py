"""The scenario verdict's touchdown speed is the model's (issue 16, defect 6): the truth
CSV carries `VehicleView.touchdown_speed`, and `crash_check` / `max_touchdown_speed` read
it. Landings at about 0.7, 2 and 5 m/s of a real Vehicle in sim time, logged by the real
`TruthCsv` at the app's and the campaigns' rates; and the rows of a logged FTC landing
where the contact and a 4 um hop fall between two rows (the verdict read 0.0 m/s)."""
from __future__ import annotations

import pytest

from sitl.scenario.expect import (RunRecord, Trace, compute_metrics, crash_check, evaluate,
                                  trace_from_truth_csv)
from sitl.scenario.schema import validate_scenario
from sitl.telemetry.flightlog import TruthCsv
from tests.flight_helpers import FlightWatch, hover_at, run_for


def _logged(v, tmp_path, rate_hz: float, seconds: float, start=None):
    """Run ``seconds`` of sim time logging the truth CSV at rate_hz (the app's sampler:
    one row each 1/rate of sim time); returns (trace, model touchdown speeds)."""
    path = tmp_path / "sysid1.csv"
    log = TruthCsv(path, v)
    step_us, nxt = int(round(1e6 / rate_hz)), [v.t_us]
    watch = FlightWatch(v)

    def each(v):
        watch(v)
        if v.t_us >= nxt[0]:
            log.sample()
            nxt[0] += step_us
    if start is not None:
        start(v)
    run_for(v, seconds, each)
    log.close()
    return trace_from_truth_csv(path), watch.touchdowns


def _verdict(tr, limit: float):
    rec = RunRecord(name="t", end_t=tr.t[-1])
    expect = validate_scenario({"timeline": [{"arm": True}],
                                "expect": {"max_touchdown_speed": limit}}, "x.yaml").expect
    met = compute_metrics(rec, tr)
    return met, evaluate(expect, rec, tr, met)[0]


@pytest.mark.parametrize("land_speed,rate_hz", [(0.7, 100.0), (2.0, 50.0)])
def test_land_at_mpc_land_speed(tmp_path, land_speed, rate_hz):
    # the descent limits (1.5 m/s) cap MPC_LAND_SPEED: raised with it
    v = hover_at(4.0, {"MPC_LAND_SPEED": land_speed, "MPC_Z_V_AUTO_DN": 2.5,
                       "MPC_Z_VEL_MAX_DN": 3.0}, settle=1.0)
    tr, touchdowns = _logged(v, tmp_path, rate_hz, 12.0, lambda v: v.commander.land())
    assert touchdowns and abs(max(touchdowns) - land_speed) < 0.1 * land_speed, touchdowns
    met, check = _verdict(tr, land_speed + 0.2)
    assert met.touchdown_speed == pytest.approx(max(touchdowns), abs=1e-6)
    assert check.ok and check.measured == pytest.approx(max(touchdowns), abs=1e-6)
    assert not met.crashed


def test_thrust_cut_at_a_height_lands_at_5_m_s(tmp_path):
    v = hover_at(1.3, settle=2.0)     # free fall from 1.27 m: 5 m/s at the ground

    def cut(v):
        for i in (1, 2, 3, 4):
            assert v.set_fault(i, 0.0) is None
    tr, touchdowns = _logged(v, tmp_path, 50.0, 3.0, cut)
    assert touchdowns and 4.5 < max(touchdowns) < 5.5, touchdowns
    met, check = _verdict(tr, 3.0)
    assert met.touchdown_speed == pytest.approx(max(touchdowns), abs=1e-6)
    assert not check.ok and met.crashed
    assert met.crash_why == f"touchdown at {max(touchdowns):.1f} m/s"


def _ftc_rows(with_td: bool) -> Trace:
    """The truth rows of motor_loss_20m_ftc's touchdown (t, d, vd, on_ground): contact at
    0.699 m/s and a hop, both between the rows at 43.28 and 43.29 s."""
    rows = [(43.26, -0.0147, 0.699, 0), (43.27, -0.00770, 0.699, 0),
            (43.28, -0.000709, 0.699, 0), (43.29, -4.13e-6, -0.000243, 0),
            (43.30, 0.0, 0.0, 1), (43.31, 0.0, 0.0, 1), (43.32, 0.0, 0.0, 1)]
    tr = Trace(source="rows")
    for t, d, vd, g in rows:
        tr.t.append(t); tr.n.append(0.0); tr.e.append(0.0); tr.d.append(d); tr.vd.append(vd)
        tr.roll.append(0.0); tr.pitch.append(0.0); tr.yaw.append(0.0)
        tr.on_ground.append(bool(g))
        if with_td:
            tr.td.append(0.0 if t < 43.29 else 0.699)
    return tr


@pytest.mark.parametrize("with_td", [True, False])
def test_contact_and_hop_between_two_rows(with_td):
    """With the truth log's column the model's figure; from telemetry alone (no column)
    the fastest descent in the last metre, not the last airborne sample's."""
    _, _, worst = crash_check(_ftc_rows(with_td))
    assert worst == pytest.approx(0.699, abs=1e-3)
