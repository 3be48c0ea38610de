"""Failsafe monitor: each check fires once per episode with the PX4 action and a short text."""
import math

import pytest

from sitl import paramdefs
from sitl.api import LandedState, Mode, VehicleState
from sitl.failsafe import Action, FailsafeMonitor
from sitl.params import ParamStore

S = 1_000_000  # [us]
AIR = LandedState.IN_AIR


def make(**params):
    store = ParamStore(paramdefs.ALL)
    for k, v in params.items():
        assert store.set(k, v) is None, k
    return store, FailsafeMonitor(store)


def flying(pos=(0.0, 0.0, -10.0), euler=(0.0, 0.0, 0.0)):
    return VehicleState(pos_ned=pos, euler=euler, on_ground=False)


def run(mon, t0, t1, dt=0.01, state=None, armed=True, mode=Mode.HOLD, landed=AIR, **kw):
    """Step from t0 to t1 [s]; return all failsafes with the time they fired."""
    state = state or flying()
    out = []
    n = int(round((t1 - t0) / dt))
    for i in range(n + 1):
        t = int((t0 + i * dt) * S)
        for fs in mon.step(t, state, armed, mode, landed, **kw):
            out.append((t / S, fs))
    return out


def test_texts_fit_statustext():
    _, mon = make(NAV_DLL_ACT=2, COM_LOW_BAT_ACT=3, GF_MAX_HOR_DIST=5.0, GF_ACTION=3)
    mon.gcs_heartbeat(0)
    got = run(mon, 0, 15, state=flying(pos=(100.0, 0.0, -10.0)), battery_remaining=0.01)
    assert got
    assert all(len(fs.text) <= 50 for _, fs in got)


def test_datalink_loss_fires_once_then_regain_reported_action_not_undone():
    _, mon = make(NAV_DLL_ACT=2, COM_DL_LOSS_T=5)
    got = run(mon, 0, 20)
    assert got == []  # no GCS ever seen: nothing to lose
    mon.gcs_heartbeat(20 * S)
    got = run(mon, 20, 40)
    assert len(got) == 1
    t, fs = got[0]
    assert fs.kind == "datalink_lost" and fs.action == Action.RTL
    assert 25.0 < t <= 25.02
    assert "Return" in fs.text
    mon.gcs_heartbeat(40 * S)
    got = run(mon, 40, 41, mode=Mode.RTL)
    assert [(fs.kind, fs.action) for _, fs in got] == [("datalink_regained", Action.NONE)]
    # a second loss is a new episode
    got = run(mon, 41, 50, mode=Mode.RTL)
    assert [fs.kind for _, fs in got] == ["datalink_lost"]


def test_datalink_loss_disabled_reports_only():
    _, mon = make(NAV_DLL_ACT=0, COM_DL_LOSS_T=5)
    mon.gcs_heartbeat(0)
    got = run(mon, 0, 10)
    assert [(fs.kind, fs.action) for _, fs in got] == [("datalink_lost", Action.NONE)]


def test_datalink_loss_while_disarmed_acts_when_armed():
    _, mon = make(NAV_DLL_ACT=1, COM_DL_LOSS_T=5)
    mon.gcs_heartbeat(0)
    got = run(mon, 0, 10, armed=False, landed=LandedState.ON_GROUND)
    assert [(fs.kind, fs.action) for _, fs in got] == [("datalink_lost", Action.NONE)]
    got = run(mon, 10, 11, armed=True)
    assert [(fs.kind, fs.action) for _, fs in got] == [("datalink_lost", Action.HOLD)]


def test_datalink_loss_on_the_ground_disarms():
    _, mon = make(NAV_DLL_ACT=3, COM_DL_LOSS_T=5)
    mon.gcs_heartbeat(0)
    st = VehicleState(on_ground=True)
    got = run(mon, 0, 6, state=st, landed=LandedState.ON_GROUND)
    assert [fs.action for _, fs in got] == [Action.DISARM]


@pytest.mark.parametrize("act,want", [(0, Action.HOLD), (3, Action.RTL), (4, Action.LAND),
                                      (5, Action.HOLD), (7, Action.DISARM)])
def test_offboard_loss_action(act, want):
    _, mon = make(COM_OBL_RC_ACT=act, COM_OF_LOSS_T=0.5)
    mon.offboard_setpoint(0)
    got = run(mon, 0, 0.4, mode=Mode.OFFBOARD)
    assert got == []
    got = run(mon, 0.4, 3, mode=Mode.OFFBOARD)
    assert len(got) == 1 and got[0][1].kind == "offboard_lost" and got[0][1].action == want
    assert got[0][0] == pytest.approx(0.51)


def test_offboard_loss_uses_commander_setpoint_time_and_resets():
    _, mon = make(COM_OBL_RC_ACT=4, COM_OF_LOSS_T=1.0)
    got = run(mon, 0, 0.9, mode=Mode.OFFBOARD, last_setpoint_us=0)
    assert got == []
    got = run(mon, 1.0, 2.0, mode=Mode.OFFBOARD, last_setpoint_us=0)
    assert len(got) == 1
    # setpoints resume, then stop again: a new episode
    got = run(mon, 2.0, 2.5, mode=Mode.OFFBOARD, last_setpoint_us=2 * S)
    assert got == []
    got = run(mon, 2.5, 4.0, mode=Mode.OFFBOARD, last_setpoint_us=2 * S)
    assert len(got) == 1
    # not in offboard: never
    assert run(mon, 4, 8, mode=Mode.HOLD, last_setpoint_us=0) == []


def test_battery_levels_each_once():
    _, mon = make(COM_LOW_BAT_ACT=3)
    got = []
    for i, r in enumerate([0.3, 0.2, 0.14, 0.13, 0.06, 0.055, 0.04, 0.03, 0.0]):
        got += mon.step(i * S, flying(), True, Mode.MISSION, AIR, battery_remaining=r)
    assert [(fs.kind, fs.action) for fs in got] == [
        ("battery_low", Action.RTL), ("battery_critical", Action.LAND),
        ("battery_emergency", Action.LAND)]
    assert "14%" in got[0].text


def test_battery_low_warning_only_and_on_ground():
    _, mon = make(COM_LOW_BAT_ACT=0)
    got = mon.step(0, flying(), True, Mode.HOLD, AIR, battery_remaining=0.1)
    assert [(fs.kind, fs.action) for fs in got] == [("battery_low", Action.NONE)]
    _, mon = make(COM_LOW_BAT_ACT=2)
    got = mon.step(0, VehicleState(), False, Mode.HOLD, LandedState.ON_GROUND,
                   battery_remaining=0.06)
    assert [(fs.kind, fs.action) for fs in got] == [("battery_critical", Action.NONE)]


def test_battery_recharge_rearms_level():
    _, mon = make(COM_LOW_BAT_ACT=2)
    assert len(mon.step(0, flying(), True, Mode.HOLD, AIR, battery_remaining=0.14)) == 1
    assert mon.step(S, flying(), True, Mode.HOLD, AIR, battery_remaining=0.16) == []
    assert mon.step(2 * S, flying(), True, Mode.HOLD, AIR, battery_remaining=0.5) == []
    assert len(mon.step(3 * S, flying(), True, Mode.HOLD, AIR, battery_remaining=0.14)) == 1


def test_geofence_horizontal_and_vertical():
    store, mon = make(GF_MAX_HOR_DIST=50.0, GF_ACTION=3)
    assert run(mon, 0, 1, state=flying(pos=(30.0, 30.0, -10.0))) == []
    got = run(mon, 1, 2, state=flying(pos=(40.0, 40.0, -10.0)))
    assert [(fs.kind, fs.action) for _, fs in got] == [("geofence", Action.RTL)]
    assert "horizontal 57 m" in got[0][1].text
    assert run(mon, 2, 3, state=flying(pos=(0.0, 0.0, -10.0))) == []
    got = run(mon, 3, 4, state=flying(pos=(0.0, 60.0, -10.0)))
    assert len(got) == 1  # back inside ended the episode
    # relative to home, not to the origin
    assert run(mon, 4, 5, state=flying(pos=(0.0, 60.0, -10.0)), home_ned=(0.0, 50.0, 0.0)) == []
    assert store.set("GF_MAX_VER_DIST", 20.0) is None
    assert store.set("GF_ACTION", 5) is None
    got = run(mon, 5, 6, state=flying(pos=(0.0, 0.0, -25.0)), home_ned=(0.0, 0.0, -2.0))
    assert [(fs.kind, fs.action) for _, fs in got] == [("geofence", Action.LAND)]
    assert "vertical 23 m" in got[0][1].text


def test_geofence_off_by_default_and_not_when_disarmed():
    _, mon = make()
    assert run(mon, 0, 1, state=flying(pos=(1e4, 0.0, -500.0))) == []
    _, mon = make(GF_MAX_HOR_DIST=10.0)
    assert run(mon, 0, 1, state=flying(pos=(100.0, 0.0, 0.0)), armed=False) == []


def test_flip_needs_trigger_time_then_latches_until_rearmed():
    _, mon = make(FD_FAIL_R=60, FD_FAIL_R_TTRI=0.3)
    tilt = flying(euler=(math.radians(70), 0.0, 0.0))
    level = flying()
    assert run(mon, 0, 0.2, state=tilt) == []
    assert run(mon, 0.21, 0.5, state=level) == []      # short excursion: no failure
    got = run(mon, 1.0, 2.0, state=tilt)
    assert len(got) == 1
    t, fs = got[0]
    assert fs.kind == "flip" and fs.action == Action.DISARM and fs.event_kind == "crash"
    assert t == pytest.approx(1.3)
    assert fs.text.startswith("crash detected")
    assert mon.crashed
    # disarmed by the action, still crashed
    assert run(mon, 2, 3, state=tilt, armed=False, landed=LandedState.ON_GROUND) == []
    assert mon.crashed
    run(mon, 3, 3, state=level, armed=True, landed=LandedState.ON_GROUND)
    assert not mon.crashed


def test_pitch_flip_and_disabled_check():
    _, mon = make(FD_FAIL_P=90, FD_FAIL_P_TTRI=0.1)
    assert run(mon, 0, 1, state=flying(euler=(0.0, math.radians(80), 0.0))) == []
    got = run(mon, 1, 2, state=flying(euler=(0.0, math.radians(95), 0.0)))
    assert [fs.kind for _, fs in got] == ["flip"]
    _, mon = make(FD_FAIL_R=0, FD_FAIL_P=0)
    assert run(mon, 0, 2, state=flying(euler=(3.0, 1.5, 0.0))) == []


def test_crash_on_hard_touchdown_only():
    _, mon = make(SIM_CRASH_SPD=3.0)
    air, ground = flying(), VehicleState(on_ground=True)
    mon.step(0, air, True, Mode.LAND, LandedState.LANDING)
    assert mon.step(1, ground, True, Mode.LAND, LandedState.LANDING, touchdown_speed=0.7) == []
    mon.step(2, air, True, Mode.HOLD, AIR)
    got = mon.step(3, ground, True, Mode.HOLD, AIR, touchdown_speed=6.2)
    assert [(fs.kind, fs.action) for fs in got] == [("crash", Action.DISARM)]
    assert "6.2 m/s" in got[0].text
    # the touchdown speed stays readable while on the ground: no second report
    assert mon.step(4, ground, False, Mode.HOLD, LandedState.ON_GROUND, touchdown_speed=6.2) == []


def test_crash_suppresses_other_actions_in_the_same_step():
    _, mon = make(SIM_CRASH_SPD=3.0, GF_MAX_HOR_DIST=1.0)
    mon.step(0, flying(pos=(0.0, 0.0, -5.0)), True, Mode.HOLD, AIR)
    got = mon.step(1, VehicleState(pos_ned=(5.0, 0.0, 0.0), on_ground=True), True, Mode.HOLD,
                   AIR, touchdown_speed=10.0)
    assert [fs.kind for fs in got] == ["crash"]


def test_link_loss_also_needs_wall_time_when_known():
    """At a speed factor of 20 a GCS heartbeat every wall second is 20 s of sim time apart:
    that live link must not be flagged; one silent for GCS_WALL_GRACE_S of wall time is."""
    from sitl.failsafe import GCS_WALL_GRACE_S, SETPOINT_WALL_GRACE_S
    _, mon = make(NAV_DLL_ACT=1, COM_DL_LOSS_T=5)
    mon.gcs_heartbeat(0, wall_s=100.0)
    mon.wall_now(101.0)  # 1 s wall later, 20 s sim later: still alive
    assert mon.step(20 * S, flying(), True, Mode.HOLD, AIR) == []
    mon.wall_now(100.0 + GCS_WALL_GRACE_S + 0.01)
    got = mon.step(21 * S, flying(), True, Mode.HOLD, AIR)
    assert [(fs.kind, fs.action) for fs in got] == [("datalink_lost", Action.HOLD)]
    _, mon = make(COM_OBL_RC_ACT=5, COM_OF_LOSS_T=1.0)
    mon.offboard_setpoint(0, wall_s=50.0)
    mon.wall_now(50.2)
    assert mon.step(3 * S, flying(), True, Mode.OFFBOARD, AIR, last_setpoint_us=0) == []
    mon.wall_now(50.0 + SETPOINT_WALL_GRACE_S + 0.01)
    got = mon.step(4 * S, flying(), True, Mode.OFFBOARD, AIR, last_setpoint_us=0)
    assert [fs.kind for fs in got] == ["offboard_lost"]


def test_hard_touchdown_followed_by_a_bounce_is_still_a_crash():
    """Crash detection runs at the outer-loop rate; a hard touchdown that bounces back into
    the air within one outer period must still be caught (the model keeps the peak)."""
    from sitl.config import load_config
    from sitl.model.plant import plant_from_config
    q = plant_from_config(load_config())
    q.set_state((0.0, 0.0, 0.5), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, -6.0), (0.0, 0.0, 0.0))
    for _ in range(200):          # fall onto the ground at ~6 m/s ...
        q.step((0.0,) * 4, 1e-3)
        if q.on_ground:
            break
    assert q.on_ground
    for _ in range(30):           # ... and leave it again at full thrust within 30 ms
        q.step((q.f_max,) * 4, 1e-3)
    assert not q.on_ground and q.touchdown_speed > 5.0
    peak = q.take_touchdown_peak()
    assert peak > 5.0 and q.take_touchdown_peak() == 0.0
    _, mon = make(SIM_CRASH_SPD=3.0)
    got = mon.step(1, flying(), True, Mode.HOLD, AIR, touchdown_speed=peak)
    assert [fs.kind for fs in got] == ["crash"]


@pytest.mark.parametrize("act,want", [(0, Action.NONE), (1, Action.HOLD), (2, Action.RTL),
                                      (3, Action.LAND), (5, Action.TERMINATE), (6, Action.DISARM)])
def test_manual_control_loss_action(act, want):
    _, mon = make(NAV_RCL_ACT=act, COM_RC_LOSS_T=0.5)
    assert run(mon, 0, 0.5, mode=Mode.POSCTL, last_sticks_us=0) == []
    got = run(mon, 0.5, 3, mode=Mode.POSCTL, last_sticks_us=0)
    assert [(fs.kind, fs.action) for _, fs in got] == [("manual_lost", want)]
    assert got[0][0] == pytest.approx(0.51)
    assert mon.manual_lost(3 * S, 0)


def test_manual_control_loss_only_in_stick_modes_and_on_ground_disarms():
    _, mon = make(NAV_RCL_ACT=2, COM_RC_LOSS_T=0.5)
    for mode in (Mode.HOLD, Mode.MISSION, Mode.OFFBOARD, Mode.RTL):   # sticks never needed
        assert [fs.kind for _, fs in run(mon, 0, 2, mode=mode, last_sticks_us=0,
                                         last_setpoint_us=0)
                if fs.kind == "manual_lost"] == []
    st = VehicleState(on_ground=True)
    got = run(mon, 2, 3, state=st, mode=Mode.POSCTL, landed=LandedState.ON_GROUND,
              last_sticks_us=0)
    assert [fs.action for _, fs in got] == [Action.DISARM]
    # sticks resume, then stop again: a new episode
    assert run(mon, 3, 3.4, mode=Mode.POSCTL, last_sticks_us=3 * S) == []
    assert len(run(mon, 3.4, 4, mode=Mode.POSCTL, last_sticks_us=3 * S)) == 1
