"""PX4's sensor and system failure injection (MAV_CMD_INJECT_FAILURE, sitl/failures.py):
each unit and type PX4 implements is ACCEPTED and changes what the sensors and status
messages say; the others UNSUPPORTED, NaN and out-of-range instances DENIED, nothing
changing on a refusal; param5 ends a failure in sim time; the vehicle's reactions (GPS
loss -> dead reckoning then descend, battery -> failsafe, RC -> manual-control loss,
MAVLink -> data-link loss). Bytes in, bytes out (tests/mavlink_rig.py), and the Vehicle
flown directly in sim time."""
import math

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl import failures as fl
from sitl.api import Mode
from sitl.config import load_config
from sitl.vehicle import Vehicle
from tests.flight_helpers import run_for
from tests.mavlink_rig import Rig, acks, of_type, texts

NAN = math.nan
ACC, UNS, DEN = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_UNSUPPORTED, mav.MAV_RESULT_DENIED


@pytest.fixture
def rig():
    return Rig(instance=131, strict=True)


def _inject(rig, unit, ftype, inst=0, p4=0.0, p5=0.0):
    r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, unit, ftype, inst, p4, p5)
    a = acks(r)
    assert len(a) == 1     # one ACK each
    return a[0].result, r


def test_every_supported_unit_and_type_is_accepted_and_cleared(rig):
    for unit, types in fl.TYPES.items():
        if unit == fl.MOTOR:
            continue
        for t in types:
            res, r = _inject(rig, unit, t, p4=5.0 if t == fl.WRONG else 0.0)
            assert res == ACC, (unit, t)
            assert rig.vehicle.failure_type(unit) == t
            rig.run(0.01)
            name = fl.UNIT_NAMES[unit]
            assert f"{name}:{fl.TYPE_NAMES[t]}" in rig.vehicle.injected_failures()
            assert any("failure injected" in x for x in texts(rig.replies())), (unit, t)
            res, _ = _inject(rig, unit, fl.OK)
            assert res == ACC and rig.vehicle.failure_type(unit) == fl.OK
    assert rig.vehicle.injected_failures() == ()


def test_unsupported_and_denied_change_nothing(rig):
    v = rig.vehicle
    for unit, t in ((fl.GPS, fl.GARBAGE), (fl.MAG, fl.WRONG), (fl.GYRO, fl.SLOW),
                    (fl.BARO, fl.INTERMITTENT), (fl.BATTERY, fl.STUCK), (fl.BATTERY, fl.GARBAGE), (5, fl.OFF),
                    (8, fl.OFF), (102, fl.OFF), (fl.RC_SIGNAL, fl.DELAYED), (fl.GPS, 9),
                    (fl.GPS, 1.5), (200, 1)):
        res, _ = _inject(rig, unit, t)
        assert res == UNS, (unit, t)
    for p in ((fl.GPS, fl.OFF, 2), (fl.GPS, fl.OFF, -1), (fl.MAG, fl.OFF, 1.5),
              (NAN, fl.OFF, 0), (fl.GPS, NAN, 0), (fl.GPS, fl.OFF, 0, 0.0, -1.0),
              (fl.GPS, fl.OFF, 0, 0.0, math.inf), (fl.GPS, fl.WRONG, 0, 5000.0)):
        res, r = _inject(rig, *p)
        assert res == DEN, p
        assert texts(r), p
    assert v.injected_failures() == () and v.state.lam == (1.0,) * 4
    v.params.set("SYS_FAILURE_EN", 0)
    res, _ = _inject(rig, fl.GPS, fl.OFF)
    assert res == DEN and v.injected_failures() == ()


def test_sensor_messages_and_health_bits(rig):
    v = rig.vehicle
    rig.run(0.5)
    rig.drain()
    _inject(rig, fl.GPS, fl.OFF)
    _inject(rig, fl.MAG, fl.STUCK)
    _inject(rig, fl.BARO, fl.OFF)
    rig.run(1.0)
    msgs = rig.all_sent("api")
    ss = of_type(msgs, "SYS_STATUS")[-1]
    for bit in (mav.MAV_SYS_STATUS_SENSOR_GPS, mav.MAV_SYS_STATUS_SENSOR_3D_MAG,
                mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE):
        assert ss.onboard_control_sensors_present & bit and ss.onboard_control_sensors_enabled & bit
        assert not ss.onboard_control_sensors_health & bit
    assert ss.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    gps = of_type(msgs, "GPS_RAW_INT")[-1]
    assert gps.fix_type == mav.GPS_FIX_TYPE_NO_GPS and gps.satellites_visible == 0
    imu = of_type(msgs, "HIGHRES_IMU")[-5:]
    assert all(m.fields_updated & 0xA00 == 0 and m.abs_pressure == 0.0 for m in imu)
    assert len({(m.xmag, m.ymag, m.zmag) for m in imu}) == 1      # stuck: the same sample
    assert len({m.xacc for m in imu}) > 1                          # the others still live
    _inject(rig, fl.GPS, fl.OK)
    _inject(rig, fl.GPS, fl.WRONG, p4=20.0)
    rig.drain()
    rig.run(1.0)
    g = of_type(rig.all_sent("api"), "GPS_RAW_INT")[-1]
    lat0 = v.home.ned_to_lla(*v.state.pos_ned)[0]
    assert (g.lat * 1e-7 - lat0) * 111_200 == pytest.approx(20.0, abs=2.0)   # 20 m north


def test_duration_clears_in_sim_time(rig):
    v = rig.vehicle
    t0 = v.t_us
    res, _ = _inject(rig, fl.MAG, fl.OFF, p5=0.25)
    assert res == ACC
    v.run_until(t0 + 240_000)
    assert v.failure_type(fl.MAG) == fl.OFF
    v.run_until(t0 + 260_000)
    assert v.failure_type(fl.MAG) == fl.OK
    assert any(e.text == "Compass failure cleared" for e in v.events)


def test_mavlink_signal_off_the_vehicle_hears_nothing_but_inject_failure(rig):
    v = rig.vehicle
    _inject(rig, fl.MAVLINK_SIGNAL, fl.OFF)
    r = rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert acks(r) == [] and not v.armed          # not heard: no ACK at all
    res, _ = _inject(rig, fl.MAVLINK_SIGNAL, fl.OK)
    assert res == ACC
    r = rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert acks(r)[0].result == ACC and v.armed


def _hover(alt=20.0, **over):
    v = Vehicle(load_config(overrides=over or None), instance=132)
    v.commander.arm()
    v.commander.takeoff(alt)
    run_for(v, 12.0)
    assert v.commander.mode == Mode.HOLD and -v.state.pos_ned[2] > alt - 1.0
    return v


def test_gps_off_in_hold_dead_reckons_then_descends_and_lands():
    v = _hover()
    t0 = v.t_us
    v.inject_failure(fl.GPS, fl.OFF)
    run_for(v, 5.5)     # within EKF2_NOAID_TOUT + COM_POS_FS_DELAY: still holding
    assert v.commander.mode == Mode.HOLD
    run_for(v, 1.0)
    assert v.commander.mode == Mode.LAND
    texts_ = [(e.t_us - t0, e.text) for e in v.events if e.t_us >= t0]
    assert any(t == "GPS lost: dead reckoning" for _, t in texts_)
    assert any(t == "Local position estimate invalid" and 4.9e6 <= dt <= 5.1e6
               for dt, t in texts_)
    run_for(v, 40.0)
    assert v.state.on_ground and not v.crashed and v.touchdown_speed < 1.0


def test_battery_failure_is_unhealthy_and_lands():
    v = _hover(10.0)
    v.inject_failure(fl.BATTERY, fl.OFF)
    assert v.battery_reading().charge_state == 6   # MAV_BATTERY_CHARGE_STATE_UNHEALTHY
    run_for(v, 1.0)
    assert v.commander.mode == Mode.LAND
    run_for(v, 25.0)
    assert v.state.on_ground and not v.crashed


def test_battery_wrong_reads_just_below_critical_and_lands():
    """PX4's "battery wrong": the charge reported just below BAT_CRIT_THR (SYS_FAIL_BAT_LVL
    default: Critical) -> the critical battery failsafe -> Land."""
    v = _hover(10.0)
    v.inject_failure(fl.BATTERY, fl.WRONG)
    r = v.battery_reading()
    assert r.remaining == pytest.approx(v.params["BAT_CRIT_THR"] - 0.01)
    assert r.charge_state == 3           # MAV_BATTERY_CHARGE_STATE_CRITICAL
    run_for(v, 1.0)
    assert v.commander.mode == Mode.LAND
    assert any("Critical battery" in e.text for e in v.events)


def test_rc_signal_off_is_manual_control_loss():
    v = _hover(10.0)
    wall = 1000.0
    v.manual_control(0.0, 0.0, 0.0, 0.5, wall)
    assert v.set_mode(Mode.POSCTL).ok
    for _ in range(20):
        wall += 0.05
        v.manual_control(0.0, 0.0, 0.0, 0.5, wall)
        v.link_wall_time(wall)
        run_for(v, 0.05)
    v.inject_failure(fl.RC_SIGNAL, fl.OFF)
    for _ in range(100):          # the sticks keep coming; the failed receiver drops them
        wall += 0.05
        v.manual_control(0.0, 0.0, 0.0, 0.5, wall)
        v.link_wall_time(wall)
        run_for(v, 0.05)
    assert any(e.data.get("failsafe") == "manual_lost" for e in v.events)
    assert v.commander.mode != Mode.POSCTL


def test_estimator_status_flags_follow_gps_loss_and_glitch(rig):
    v = rig.vehicle
    rig.run(1.1)
    ok = of_type(rig.all_sent("api"), "ESTIMATOR_STATUS")[-1]
    assert ok.flags & mav.ESTIMATOR_POS_HORIZ_ABS and ok.flags & mav.ESTIMATOR_ATTITUDE
    assert not ok.flags & mav.ESTIMATOR_GPS_GLITCH
    _inject(rig, fl.GPS, fl.WRONG, p4=20.0)
    rig.drain()
    rig.run(1.1)
    assert of_type(rig.all_sent("api"), "ESTIMATOR_STATUS")[-1].flags & mav.ESTIMATOR_GPS_GLITCH
    _inject(rig, fl.GPS, fl.OFF)
    rig.drain()
    rig.run(6.5)
    st = of_type(rig.all_sent("api"), "ESTIMATOR_STATUS")[-1]
    assert not st.flags & mav.ESTIMATOR_POS_HORIZ_ABS and st.flags & mav.ESTIMATOR_ATTITUDE
    assert st.pos_horiz_accuracy > 10.0
    assert v.estimator_flags() == st.flags


def test_scenario_actions_wind_and_failure(tmp_path):
    from sitl.scenario.schema import ScenarioError, load_scenario
    good = tmp_path / "s.yaml"
    good.write_text("timeline:\n  - wind: {speed: 8, direction: 270, turbulence: 7.7}\n"
                    "  - arm: true\n  - failure: {unit: gps, type: off, duration: 5}\n"
                    "  - failure: {unit: gps, type: wrong, value: 20}\n")
    steps = load_scenario(good).timeline
    assert steps[0].args == {"values": {"SIM_WIND_SPD": 8.0, "SIM_WIND_DIR": 270.0,
                                        "SIM_WIND_TURB": 7.7}}
    assert steps[2].args == {"unit": fl.GPS, "type": fl.OFF, "instance": 0, "duration": 5.0,
                             "value": 0.0}
    assert steps[3].args["type"] == fl.WRONG
    for bad in ("wind: {speed: 99}", "wind: {gusty: 1}", "failure: {unit: gps, type: slow}",
                "failure: {unit: lidar, type: off}", "failure: {unit: mag, type: off, instance: 2}"):
        p = tmp_path / "b.yaml"
        p.write_text(f"timeline:\n  - {bad}\n")
        with pytest.raises(ScenarioError):
            load_scenario(p)
