"""Telemetry content: frames and units at the boundary, motor channels, sensor noise (seeded,
configurable, off the state messages by default), STATUSTEXT chunking. No sockets."""
import math
import statistics

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.api import Severity
from tests.mavlink_rig import Rig, acks, of_type, texts


def _collect(rig, seconds=2.0):
    rig.node.poll()
    rig.drain()
    rig.run(seconds)
    return rig.all_sent("gcs")


def test_state_messages_carry_ground_truth_at_rest():
    rig = Rig(instance=1)
    msgs = _collect(rig)
    st = rig.vehicle.state
    g = of_type(msgs, "GLOBAL_POSITION_INT")[-1]
    assert g.lat == round(st.lat_deg * 1e7) and g.lon == round(st.lon_deg * 1e7)
    assert abs(g.alt - st.alt_amsl * 1000) <= 1 and abs(g.relative_alt) <= 1
    lp = of_type(msgs, "LOCAL_POSITION_NED")[-1]
    assert (lp.x, lp.y, lp.z) == pytest.approx(st.pos_ned, abs=1e-5)
    aq = of_type(msgs, "ATTITUDE_QUATERNION")[-1]
    assert (aq.q1, aq.q2, aq.q3, aq.q4) == pytest.approx(st.q_frd_ned, abs=1e-6)
    att = of_type(msgs, "ATTITUDE")[-1]
    assert (att.roll, att.pitch, att.yaw) == pytest.approx(st.euler, abs=1e-6)
    es = of_type(msgs, "EXTENDED_SYS_STATE")[-1]
    assert es.landed_state == mav.MAV_LANDED_STATE_ON_GROUND
    hp = of_type(msgs, "HOME_POSITION")[-1]
    assert abs(hp.latitude - g.lat) <= 1 and abs(hp.altitude - g.alt) <= 1
    # disarmed: PWM at the disarmed value on channels 1..4, both messages agree
    so = of_type(msgs, "SERVO_OUTPUT_RAW")[-1]
    ao = of_type(msgs, "ACTUATOR_OUTPUT_STATUS")[-1]
    assert [so.servo1_raw, so.servo2_raw, so.servo3_raw, so.servo4_raw] == [900] * 4
    assert ao.actuator[:4] == [900.0] * 4 and ao.active == 4
    bs = of_type(msgs, "BATTERY_STATUS")[-1]
    assert 14.0 < bs.voltages[0] / 1000 < 17.5 and 90 <= bs.battery_remaining <= 100
    st_ = of_type(msgs, "SYSTEM_TIME")[-1]
    assert st_.time_boot_ms == pytest.approx(rig.vehicle.t_us / 1000, abs=1000)


def test_motor_channels_follow_commanded_thrust_in_flight():
    rig = Rig(instance=1)
    rig.run(0.5)
    cm = rig.vehicle.commander
    assert cm.takeoff(None).ok and cm.arm().ok
    rig.run(8.0)
    rig.vehicle.params.set("SIM_MOT2_LAMBDA", 0.8)
    msgs = _collect(rig, 3.0)
    so = of_type(msgs, "SERVO_OUTPUT_RAW")[-1]
    pwm = [so.servo1_raw, so.servo2_raw, so.servo3_raw, so.servo4_raw]
    f_max = rig.vehicle.model.f_max
    st = rig.vehicle.state
    for i in range(4):
        assert pwm[i] == pytest.approx(1000 + 1000 * st.f_cmd[i] / f_max, abs=30)
    # motor 2 lost 20 %: its channel (2) is commanded harder than its neighbours' mean
    assert pwm[1] > (pwm[0] + pwm[2]) / 2
    ss = of_type(msgs, "SYS_STATUS")[-1]
    assert not ss.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    vfr = of_type(msgs, "VFR_HUD")[-1]
    assert 20 < vfr.throttle < 80 and vfr.alt == pytest.approx(st.alt_amsl, abs=0.2)
    es = of_type(msgs, "EXTENDED_SYS_STATE")[-1]
    assert es.landed_state == mav.MAV_LANDED_STATE_IN_AIR


def _imu_stats(rig, seconds=4.0):
    msgs = _collect(rig, seconds)
    imu = of_type(msgs, "HIGHRES_IMU")
    return imu, msgs


def test_ned_to_frd_rotation_signs():
    """Heading east (NED yaw +90 deg): north is on the left (FRD -y), east straight ahead;
    nose up 30 deg: straight down is partly behind (FRD -x)."""
    from sitl.model.frames import euler_to_quat as quat_from_euler
    from sitl.sensors import rotate_ned_to_frd
    q = quat_from_euler(0.0, 0.0, math.pi / 2)
    assert rotate_ned_to_frd(q, (1.0, 0.0, 0.0)) == pytest.approx((0.0, -1.0, 0.0), abs=1e-12)
    assert rotate_ned_to_frd(q, (0.0, 1.0, 0.0)) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    q = quat_from_euler(0.0, math.radians(30.0), 0.0)
    assert rotate_ned_to_frd(q, (0.0, 0.0, 1.0)) == pytest.approx((-0.5, 0.0, math.sqrt(0.75)),
                                                                  abs=1e-12)


def test_high_voltage_pack_still_streams_sys_status():
    """BAT1_N_CELLS = 16 at 4.35 V (allowed) is 69.6 V: over a uint16 in mV. SYS_STATUS
    (MAVSDK's health) and BATTERY_STATUS must still go out, saturated."""
    rig = Rig(instance=1, overrides={"params": {"BAT1_N_CELLS": 16, "BAT1_V_CHARGED": 4.35}})
    assert rig.vehicle.battery.voltage * 1000 > 65535
    msgs = _collect(rig)
    ss, bs = of_type(msgs, "SYS_STATUS"), of_type(msgs, "BATTERY_STATUS")
    assert ss and bs and rig.node.streams.errors == 0
    assert ss[-1].voltage_battery == 65534 and bs[-1].voltages[0] == 65534


def test_sensor_noise_seeded_and_configured():
    # white noise of the density at the IMU rate, a constant bias, no random turn-on bias
    over = {"sensors": {"gyro_noise_density": 0.01 / 20.0, "accel_noise_density": 0.01,
                        "imu_rate_hz": 400.0, "gyro_bias": [0.02, 0, 0], "gyro_bias0": 0.0,
                        "accel_bias0": 0.0, "gps_noise_h": 1.0, "seed": 7}}
    a = Rig(instance=1, overrides=over)
    imu, msgs = _imu_stats(a)
    zs = [m.zacc for m in imu]
    gx = [m.xgyro for m in imu]
    assert statistics.fmean(zs) == pytest.approx(-rig_g(a), abs=0.05)   # specific force, FRD
    assert statistics.stdev(zs) == pytest.approx(0.2, rel=0.25)
    assert statistics.fmean(gx) == pytest.approx(0.02, abs=0.004)        # bias
    assert statistics.stdev(gx) == pytest.approx(0.01, rel=0.25)
    gps = of_type(msgs, "GPS_RAW_INT")
    assert len({m.lat for m in gps}) > 1 and gps[-1].fix_type == 3
    assert all(10 <= m.satellites_visible <= 16 and 50 <= m.eph <= 120 for m in gps)
    # state messages stay exact by default
    lp = of_type(msgs, "LOCAL_POSITION_NED")
    assert {(m.x, m.y) for m in lp} == {(0.0, 0.0)} or max(abs(m.x) for m in lp) < 1e-6
    # same seed -> same noise; another seed -> other noise
    b = Rig(instance=1, overrides=over)
    assert [m.zacc for m in _imu_stats(b)[0]] == zs
    c = Rig(instance=1, overrides={"sensors": {**over["sensors"], "seed": 8}})
    assert [m.zacc for m in _imu_stats(c)[0]] != zs


def rig_g(rig):
    return rig.cfg["vehicle.g"]


def test_noise_on_state_switch_and_noise_off():
    on = Rig(instance=1, overrides={"sensors": {"noise_on_state": True, "gps_noise_h": 0.5}})
    lp = of_type(_collect(on), "LOCAL_POSITION_NED")
    assert statistics.stdev([m.x for m in lp]) == pytest.approx(0.5, rel=0.3)
    off = Rig(instance=1, overrides={"sensors": {"noise": False}})
    imu = of_type(_collect(off), "HIGHRES_IMU")
    assert {m.xgyro for m in imu} == {0.0}


def test_statustext_chunks_long_texts():
    rig = Rig(instance=1)
    rig.drain()
    long = "x" * 60 + " end"
    rig.node.statustext(Severity.WARNING, long)
    st = of_type(rig.replies(), "STATUSTEXT")
    assert len(st) == 2 and st[0].id == st[1].id != 0 and [s.chunk_seq for s in st] == [0, 1]
    assert texts(rig.replies()) == [long]
    rig.drain()
    rig.node.statustext(Severity.INFO, "short")
    assert [(s.text, s.id) for s in of_type(rig.replies(), "STATUSTEXT")] == [("short", 0)]


def test_takeoff_altitude_p7_relative_or_amsl_and_speed():
    rig = Rig(instance=1)
    rig.run(0.5)
    home_alt = rig.cfg["home.home_alt"]
    r = rig.cmd(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 6.0)             # MAVProxy: relative
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert acks(rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))[0].result == mav.MAV_RESULT_ACCEPTED
    rig.run(12.0)
    assert -rig.vehicle.state.pos_ned[2] == pytest.approx(6.0, abs=0.3)
    r = rig.cmd(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, home_alt + 9.0)  # QGC: AMSL
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    rig.run(10.0)
    assert -rig.vehicle.state.pos_ned[2] == pytest.approx(9.0, abs=0.3)
    r = rig.cmd(mav.MAV_CMD_DO_CHANGE_SPEED, 1, 3.0, -1)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    r = rig.cmd(mav.MAV_CMD_DO_CHANGE_SPEED, 1, -5.0, -1)
    assert acks(r)[0].result == mav.MAV_RESULT_DENIED and texts(r)
    r = rig.cmd(mav.MAV_CMD_DO_CHANGE_SPEED, 2, 1.0, -1)                    # climb speed
    assert acks(r)[0].result == mav.MAV_RESULT_UNSUPPORTED


def test_legacy_float_mission_item_converted_and_echoed():
    rig = Rig(instance=1)
    lat, lon = rig.cfg["home.home_lat"] + 1e-4, rig.cfg["home.home_lon"]
    r = rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, 1, 0))
    assert of_type(r, "MISSION_REQUEST_INT")[0].seq == 0
    r = rig.send(mav.MAVLink_mission_item_message(rig.sysid, 1, 0, 3, 16, 0, 1, 0, 1, 0,
                                                  math.nan, lat, lon, 7.0, 0))
    assert of_type(r, "MISSION_ACK")[0].type == mav.MAV_MISSION_ACCEPTED
    it = rig.vehicle.commander.mission_items[0]
    assert abs(it.x - lat * 1e7) < 50 and abs(it.y - lon * 1e7) < 50   # float32 on the wire
    got = of_type(rig.send(mav.MAVLink_mission_request_message(rig.sysid, 1, 0, 0)), "MISSION_ITEM")
    assert got[0].x == pytest.approx(lat, abs=1e-6) and got[0].z == 7.0


def test_on_request_streams_altitude_and_odometry():
    rig = Rig(instance=1)
    rig.run(0.5)
    assert rig.vehicle.commander.takeoff(3.0).ok and rig.vehicle.commander.arm().ok
    rig.run(8.0)
    for mid in (mav.MAVLINK_MSG_ID_ALTITUDE, mav.MAVLINK_MSG_ID_ODOMETRY):
        r = rig.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 50000)   # 20 Hz
        assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    rig.drain()
    rig.run(1.0)
    alt = of_type(rig.replies(), "ALTITUDE")
    odo = of_type(rig.replies(), "ODOMETRY")
    assert abs(len(alt) - 20) <= 1 and abs(len(odo) - 20) <= 1
    st = rig.vehicle.state
    assert alt[-1].altitude_relative == pytest.approx(-st.pos_ned[2], abs=0.05)
    assert (odo[-1].x, odo[-1].y, odo[-1].z) == pytest.approx(st.pos_ned, abs=0.05)
    assert odo[-1].child_frame_id == mav.MAV_FRAME_BODY_FRD


def test_sys_status_and_battery_status_round_the_charge_alike(monkeypatch):
    """Both messages carry the same percentage for the same state of charge (99.6 % -> 100)."""
    rig = Rig(instance=1)
    real = rig.vehicle.battery_reading
    monkeypatch.setattr(rig.vehicle, "battery_reading", lambda: real()._replace(remaining=0.996))
    msgs = _collect(rig)
    ss, bs = of_type(msgs, "SYS_STATUS"), of_type(msgs, "BATTERY_STATUS")
    assert ss and bs
    assert ss[-1].battery_remaining == bs[-1].battery_remaining == 100


def test_sys_status_geofence_bits():
    """No fence: GEOFENCE not present but healthy (MAVProxy says "fence breach" whenever
    the health bit is clear). A fence: present and enabled; outside it: unhealthy."""
    G = mav.MAV_SYS_STATUS_GEOFENCE
    rig = Rig(instance=1)
    v = rig.vehicle
    v.params.set("GF_MAX_HOR_DIST", 0.0)
    v.params.set("GF_MAX_VER_DIST", 0.0)
    m = rig.node.streams.build("SYS_STATUS")
    assert not m.onboard_control_sensors_present & G and m.onboard_control_sensors_health & G
    v.params.set("GF_MAX_HOR_DIST", 5.0)
    v.params.set("GF_ACTION", 1)                 # warning only
    m = rig.node.streams.build("SYS_STATUS")
    assert m.onboard_control_sensors_present & G and m.onboard_control_sensors_enabled & G
    assert m.onboard_control_sensors_health & G
    assert v.commander.arm(force=True).ok
    v.model.set_state((10.0, 0.0, 5.0), (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3)  # NWU
    v.state.refresh(v.t_us)
    rig.run(0.05)
    m = rig.node.streams.build("SYS_STATUS")
    assert m.onboard_control_sensors_present & G and not m.onboard_control_sensors_health & G
