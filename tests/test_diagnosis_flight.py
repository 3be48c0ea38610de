"""Issue 14's numbers in-process on a Vehicle (default vehicle and sensor noise, no
sockets): the hover step, a fault in a square mission, complete loss, no false alarm in
missions (a short version; tools/bench_diagnosis.py flies the 30 minutes), and the
lam_hat allocation (CTL_FTC_MODE 3) against mode 0 in forward flight."""

import pytest

from sitl.api import MotorDiagnosis
from tests.diag_flights import (false_alarms, forward_step, hover, hover_step,
                                loss_identified, run, square_step, vehicle)

SEEDS = range(5)


@pytest.mark.slow
def test_hover_step_to_half_flagged_isolated_and_converged():
    for seed in SEEDS:
        w = hover_step(seed, motor=1, lam=0.5)
        print(seed, "flag", w.flag_t, "converged", w.conv_t, "worst after 1.5 s", w.worst)
        assert w.flag_t[0] is not None and w.flag_t[0] <= 0.3
        assert w.flag_t[1:] == [None, None, None]
        assert w.conv_t[0] <= 1.5 and w.worst[0] <= 0.05
        assert max(w.worst[1:]) <= 0.05
        ev = [e for e in w.vehicle.events if e.kind == "diagnosis"]
        assert len(ev) == 1 and ev[0].text.startswith("motor 1 degraded: lambda 0.")
        assert ev[0].data["motor"] == 1 and ev[0].data["degraded"] is True


def test_recovery_is_reported_healthy():
    w = hover_step(0, motor=2, lam=0.6, watch_s=1.0)
    v = w.vehicle
    assert v.diagnosis.degraded == (False, True, False, False)
    assert v.set_fault(2, 1.0) is None
    run(v, 2.0)
    assert v.diagnosis.degraded == (False,) * 4
    texts = [e.text for e in v.events if e.kind == "diagnosis"]
    assert texts[0].startswith("motor 2 degraded") and texts[-1].startswith("motor 2 healthy")


def test_complete_loss_identified_within_100_ms():
    worst = max(loss_identified(seed) for seed in SEEDS)
    print("loss identified after", worst, "s (worst of 5 seeds)")
    assert worst <= 0.1


@pytest.mark.slow
def test_square_mission_lambda3_07_tracked_within_3_s():
    for seed in (0, 1):
        conv, flags, speed = square_step(seed)
        print(seed, "converged", conv, "flags", flags, "speed", round(speed, 2))
        assert speed > 4.5 and conv <= 3.0
        assert flags[0] is None and flags[1] is None and flags[3] is None


@pytest.mark.slow
def test_no_false_alarm_in_healthy_missions_short():
    n, worst, t, _ = false_alarms(0, minutes=4.0)
    print("events", n, "worst |lam_hat-1|", round(worst, 3), "sim", t)
    assert n == 0 and t >= 240.0


@pytest.mark.slow
def test_lam_hat_allocation_beats_mode_0_in_forward_flight():
    """lambda_1 0.55 at 5 m/s (just above the default airframe's hover-with-yaw bound 0.50:
    at exactly 0.5 no allocation can hold altitude and yaw, see docs/diagnosis.md)."""
    m0 = forward_step(0, 0, lam=0.55)
    m3 = forward_step(0, 3, lam=0.55)
    print("mode 0", m0, "mode 3", m3)
    dip, xt, hdg, ftc = m3
    assert dip < 0.3 and xt < 0.5 and hdg < 5.0 and not ftc
    assert dip < m0[0] and hdg < m0[2]


def test_diagnosis_record_and_disable():
    v = vehicle(0)
    d = v.diagnosis
    assert isinstance(d, MotorDiagnosis) and d.held and d.lam_hat == (1.0,) * 4
    assert v.params.set("FD_EST_EN", 0) is None
    assert v.diagnosis is None
    assert v.params.set("FD_EST_EN", 1) is None and v.diagnosis is not None


@pytest.mark.parametrize("name,bad", [("FD_LAM_THR", 1.5), ("FD_LAM_THR", -0.1),
                                      ("FD_EST_Q", 0.0), ("FD_EST_GATE", 1e6),
                                      ("FD_LAM_CONF", float("nan")), ("FD_EST_EN", 2),
                                      ("FD_FTC_MARG", 0.9), ("CTL_FTC_MODE", 4)])
def test_out_of_range_parameters_refused(name, bad):
    v = vehicle(0)
    before = v.params[name]
    assert v.params.set(name, bad) is not None
    assert v.params[name] == before


@pytest.mark.parametrize("phase_ms", [0, 6, 12])
def test_mode3_flies_the_rotor_loss_law_on_a_lost_motor(phase_ms):
    """Wherever the loss falls in the estimator's 20 ms window (phase), it is flown."""
    v = hover(0, params={"CTL_FTC_MODE": 3})
    run(v, phase_ms / 1000.0)
    assert v.set_fault(1, 0.0) is None
    run(v, 0.1)
    assert v.controller.ftc_engaged_motor == 1
    assert v.diagnosis.held
    run(v, 5.0)
    assert not v.crashed and -v.state.pos_ned[2] > 3.0
    assert [e for e in v.events if e.kind == "fault" and e.data.get("ftc")]
