"""Heartbeat, streams, link-level messages and the command table: bytes in, bytes out, no
sockets (tests/mavlink_rig.py)."""
import math

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode
from tests.mavlink_rig import CLIENT_ADDR, Rig, acks, of_type, texts

NAN = math.nan


@pytest.fixture
def rig():
    return Rig(instance=1)


def test_first_messages_sys_status_then_heartbeat_px4_identity(rig):
    rig.node.poll()
    msgs = rig.all_sent("api")
    types = [m.get_type() for m in msgs]
    assert types.index("SYS_STATUS") < types.index("HEARTBEAT")
    hb = of_type(msgs, "HEARTBEAT")[0]
    assert (hb.type, hb.autopilot) == (mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4)
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == mav.MAV_STATE_STANDBY
    assert Mode.from_custom_mode(hb.custom_mode) == rig.vehicle.commander.mode
    assert hb.get_srcSystem() == rig.sysid == 2 and hb.get_srcComponent() == 1
    assert hb.get_header().mlen and msgs[0]._msgbuf[0] == 0xFD     # MAVLink 2
    ss = of_type(msgs, "SYS_STATUS")[0]
    for bit in (1, 2, 4, 32, 0x10000000):   # gyro, accel, mag, GPS, pre-arm: MAVSDK health
        assert ss.onboard_control_sensors_present & bit
        assert ss.onboard_control_sensors_enabled & bit
        assert ss.onboard_control_sensors_health & bit


def test_first_contact_gets_sys_status_then_heartbeat(rig):
    new = ("127.0.0.1", 40123)
    r = rig.send(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), addr=new)
    assert [m.get_type() for m in r][:2] == ["SYS_STATUS", "HEARTBEAT"]
    assert not of_type(rig.send(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), addr=new),
                       "HEARTBEAT")   # only at first contact


EXPECTED_HZ = {"HEARTBEAT": 1, "SYS_STATUS": 2, "EXTENDED_SYS_STATE": 5, "ATTITUDE": 50,
               "ATTITUDE_QUATERNION": 50, "GLOBAL_POSITION_INT": 50, "LOCAL_POSITION_NED": 50,
               "GPS_RAW_INT": 5, "HOME_POSITION": 0.5, "BATTERY_STATUS": 1, "VFR_HUD": 10,
               "SERVO_OUTPUT_RAW": 50, "ACTUATOR_OUTPUT_STATUS": 50, "HIGHRES_IMU": 50,
               "MISSION_CURRENT": 1, "SYSTEM_TIME": 1}


def test_stream_rates_in_sim_time(rig):
    rig.node.poll()
    rig.drain()
    rig.run(10.0, poll_every_s=0.007)  # chunks not a divisor of the periods
    msgs = rig.all_sent("gcs")
    for name, hz in EXPECTED_HZ.items():
        n = len(of_type(msgs, name))
        assert abs(n - 10 * hz) <= 1, (name, n)
    # time fields follow the vehicle's sim time
    att = of_type(msgs, "ATTITUDE")
    assert abs(att[-1].time_boot_ms - rig.vehicle.t_us // 1000) <= 25
    assert att[-1].time_boot_ms > att[0].time_boot_ms


def test_set_message_interval_per_link_and_stop(rig):
    r = rig.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 100000)  # 10 Hz
    assert [a.result for a in acks(r)] == [mav.MAV_RESULT_ACCEPTED]
    r = rig.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD, -1)
    assert [a.result for a in acks(r)] == [mav.MAV_RESULT_ACCEPTED]
    rig.drain()
    rig.run(2.0)
    assert abs(len(of_type(rig.replies(), "ATTITUDE")) - 20) <= 1
    assert len(of_type(rig.replies(), "VFR_HUD")) == 0
    assert abs(len(of_type(rig.all_sent("gcs"), "ATTITUDE")) - 100) <= 1   # other link untouched
    rig.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 0)        # default
    rig.drain()
    rig.run(1.0)
    assert abs(len(of_type(rig.replies(), "ATTITUDE")) - 50) <= 1
    r = rig.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, NAN, 1000)
    assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED] and texts(r)
    r = rig.cmd(mav.MAV_CMD_GET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD)
    assert of_type(r, "MESSAGE_INTERVAL")[0].interval_us == -1
    # an interval MESSAGE_INTERVAL cannot carry (int32 us) is refused, and GET still answers
    r = rig.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD, 1e12)
    assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED] and texts(r)
    r = rig.cmd(mav.MAV_CMD_GET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD)
    assert of_type(r, "MESSAGE_INTERVAL")[0].interval_us == -1


def test_request_message_autopilot_version_home_and_unknown(rig):
    r = rig.cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert [m.get_type() for m in r][:2] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    cap = of_type(r, "AUTOPILOT_VERSION")[0].capabilities
    for bit in (1, 2, 4, 8, 16, 64, 128, 2048, 8192):
        assert cap & bit, bit
    assert not cap & mav.MAV_PROTOCOL_CAPABILITY_FTP
    assert of_type(r, "AUTOPILOT_VERSION")[0].flight_sw_version & 0xFF == 255
    r = rig.cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION)
    assert [m.get_type() for m in r][:2] == ["COMMAND_ACK", "HOME_POSITION"]
    hp = of_type(r, "HOME_POSITION")[0]
    assert abs(hp.latitude * 1e-7 - rig.cfg["home.home_lat"]) < 1e-4
    for mid in (395, 397, 435, 12345):  # COMPONENT_INFORMATION/METADATA, AVAILABLE_MODES ...
        r = rig.cmd(mav.MAV_CMD_REQUEST_MESSAGE, mid)
        assert [a.result for a in acks(r)] == [mav.MAV_RESULT_UNSUPPORTED]
    r = rig.cmd(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert [m.get_type() for m in r][:2] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]


def test_exactly_one_ack_per_command_and_unknown_unsupported(rig):
    for _ in range(3):   # retransmissions each get their ACK
        r = rig.cmd(31999)
        assert [(a.command, a.result) for a in acks(r)] == [(31999, mav.MAV_RESULT_UNSUPPORTED)]
        assert acks(r)[0].target_system == 255 and acks(r)[0].target_component == 190
        assert acks(r)[0].get_srcComponent() == 1
    r = rig.cmd(mav.MAV_CMD_REQUEST_MESSAGE, 148, target=77)     # not for us: dropped
    assert acks(r) == []
    r = rig.send(mav.MAVLink_command_long_message(rig.sysid, 154, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert acks(r) == []                                           # another component
    r = rig.send(mav.MAVLink_command_long_message(0, 0, 31999, 0, 0, 0, 0, 0, 0, 0, 0))
    assert len(acks(r)) == 1                                       # broadcast target


def test_non_finite_params_denied_with_reason(rig):
    for p1 in (NAN, math.inf, 2.0):
        r = rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, p1)
        assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED]
        assert any("param1" in t for t in texts(r)), texts(r)
    assert not rig.vehicle.commander.armed
    r = rig.cmd(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, math.inf)
    assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED]
    assert any("param7" in t for t in texts(r))
    r = rig.cmd(mav.MAV_CMD_DO_SET_MODE, 1, NAN, 0)
    assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED]
    r = rig.cmd(mav.MAV_CMD_DO_SET_MODE, 1, 99, 0)
    assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED] and texts(r)


def test_ping_and_timesync(rig):
    rig.run(0.5)
    r = rig.send(mav.MAVLink_ping_message(123456, 7, 0, 0))
    p = of_type(r, "PING")[0]
    assert (p.time_usec, p.seq, p.target_system, p.target_component) == (123456, 7, 255, 190)
    assert rig.send(mav.MAVLink_ping_message(1, 1, rig.sysid, 1)) == []   # an answer: ignored
    r = rig.send(mav.MAVLink_timesync_message(0, 987654321))
    ts = of_type(r, "TIMESYNC")[0]
    assert ts.ts1 == 987654321 and ts.tc1 == rig.vehicle.t_us * 1000


def test_answers_go_to_the_source_and_source_becomes_peer(rig):
    other = ("127.0.0.1", 40123)
    r = rig.cmd(31999, addr=other)
    assert len(acks(r)) == 1
    assert acks(rig.replies(CLIENT_ADDR)) == []
    assert other in rig.link.peers.addresses()
    rig.drain()
    rig.run(1.1)
    assert of_type(rig.replies(other), "HEARTBEAT")   # telemetry reaches the new peer


def test_v1_frames_accepted(rig):
    r = rig.send(mav.MAVLink_command_long_message(rig.sysid, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0),
                 v1=True)
    assert len(acks(r)) == 1


def test_arm_takeoff_hold_land_cycle_via_commands(rig):
    rig.run(1.0)
    r = rig.cmd(mav.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN)  # MAVSDK style
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED, texts(r)
    r = rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED, texts(r)
    rig.run(0.2)
    hb = of_type(rig.all_sent(), "HEARTBEAT")
    rig.run(1.0)
    hb = of_type(rig.all_sent(), "HEARTBEAT")[-1]
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED and hb.system_status == mav.MAV_STATE_ACTIVE
    rig.run(8.0)
    assert -rig.vehicle.state.pos_ned[2] > 1.5
    r = rig.cmd(mav.MAV_CMD_NAV_LAND)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    rig.run(25.0)
    assert not rig.vehicle.commander.armed       # auto-disarm after touchdown


def test_inject_failure_motor(rig):
    r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, 101, 1, 2)        # motor 2 OFF
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert rig.vehicle.params["SIM_MOT2_LAMBDA"] == 0.0
    rig.run(0.1)
    assert any("motor 2" in t.lower() for t in texts(rig.replies()))
    r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, 101, 4, 0, 0.6)   # WRONG, all motors, lambda 0.6
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert [rig.vehicle.params[f"SIM_MOT{i}_LAMBDA"] for i in (1, 2, 3, 4)] == [0.6] * 4
    rig.run(0.01)
    assert rig.vehicle.state.lam == pytest.approx((0.6, 0.6, 0.6, 0.6))
    r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, 101, 0, 0)        # OK -> all healthy
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert [rig.vehicle.params[f"SIM_MOT{i}_LAMBDA"] for i in (1, 2, 3, 4)] == [1.0] * 4
    for p in ((101, 4, 1, NAN), (101, 4, 1, 1.5), (101, 1, 5), (101, 1, 1.5), (101, NAN, 1)):
        r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, *p)
        assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED], p
        assert texts(r), p
    for p in ((5, 1, 0), (4, 3, 0), (101, 2, 1), (101, 7, 1)):  # flow, GPS GARBAGE, motor
        # STUCK and INTERMITTENT: what PX4 does not implement (tests/test_failure_injection.py)
        r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, *p)
        assert [a.result for a in acks(r)] == [mav.MAV_RESULT_UNSUPPORTED], p
    rig.vehicle.params.set("SYS_FAILURE_EN", 0)
    r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, 101, 1, 1)
    assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED]
    assert rig.vehicle.params["SIM_MOT1_LAMBDA"] == 1.0


def test_home_position_is_sent_at_arming_where_the_vehicle_stands(rig):
    v = rig.vehicle
    v.model.set_state((3.0, 2.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3)  # NWU
    v.state.refresh(v.t_us)
    rig.run(0.05)
    rig.drain()
    assert acks(rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))[0].result == mav.MAV_RESULT_ACCEPTED
    rig.run(0.01)
    home = of_type(rig.replies(), "HOME_POSITION")
    assert home, "HOME_POSITION not sent at arming"
    assert (home[-1].x, home[-1].y) == pytest.approx((3.0, -2.0), abs=1e-3)  # local NED
    lat, lon, _ = v.home.ned_to_lla(3.0, -2.0, 0.0)
    assert (home[-1].latitude, home[-1].longitude) == (round(lat * 1e7), round(lon * 1e7))


def test_inject_failure_with_duration_clears_in_sim_time(rig):
    """param5 (sitl extension): the vehicle ends the failure itself after that many sim
    seconds, to the step, whatever the client does meanwhile."""
    v = rig.vehicle
    v.params.set("SIM_MOT3_LAMBDA", 0.9)
    rig.run(0.01)
    t0 = v.t_us
    r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, 101, 1, 3, 0, 0.15)   # motor 3 OFF for 0.15 s
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert v.params["SIM_MOT3_LAMBDA"] == 0.0
    rig.drain()
    rig.run(0.01)    # the change is broadcast as PARAM_VALUE (a GCS's list stays true)
    pv = [m for m in of_type(rig.replies(), "PARAM_VALUE") if m.param_id == "SIM_MOT3_LAMBDA"]
    assert [m.param_value for m in pv] == [0.0]
    v.run_until(t0 + 140_000)
    assert v.state.lam[2] == 0.0
    v.run_until(t0 + 160_000)
    assert v.params["SIM_MOT3_LAMBDA"] == pytest.approx(0.9)      # what was there before
    assert v.state.lam[2] == pytest.approx(0.9)
    rig.drain()
    rig.run(0.01)
    pv = [m for m in of_type(rig.replies(), "PARAM_VALUE") if m.param_id == "SIM_MOT3_LAMBDA"]
    assert [m.param_value for m in pv] == [pytest.approx(0.9)]
    # A write in between cancels the restore (last write wins).
    rig.cmd(mav.MAV_CMD_INJECT_FAILURE, 101, 4, 1, 0.5, 0.1)
    v.params.set("SIM_MOT1_LAMBDA", 0.8)
    v.run_until(v.t_us + 300_000)
    assert v.params["SIM_MOT1_LAMBDA"] == pytest.approx(0.8)
    for p5 in (-1.0, math.inf, 1e9):
        r = rig.cmd(mav.MAV_CMD_INJECT_FAILURE, 101, 1, 2, 0, p5)
        assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED], p5
    assert v.params["SIM_MOT2_LAMBDA"] == 1.0


def test_set_mode_message_and_do_set_mode(rig):
    r = rig.send(mav.MAVLink_set_mode_message(rig.sysid, 1, Mode.POSCTL.value))
    assert acks(r) == [] and texts(r)            # no sticks yet: refused, and says why
    assert rig.vehicle.commander.mode == Mode.HOLD
    rig.send(mav.MAVLink_manual_control_message(rig.sysid, 0, 0, 500, 0, 0))  # QGC joystick
    r = rig.send(mav.MAVLink_set_mode_message(rig.sysid, 1, Mode.POSCTL.value))
    assert acks(r) == []                                     # QGC expects no ACK
    assert rig.vehicle.commander.mode == Mode.POSCTL
    assert rig.vehicle.commander.sticks.throttle == 0.0      # z 500 = centre
    r = rig.cmd(mav.MAV_CMD_DO_SET_MODE, 1 | 128, 4, 3)      # 128 is never an arm request
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert rig.vehicle.commander.mode == Mode.HOLD and not rig.vehicle.commander.armed
    r = rig.cmd(mav.MAV_CMD_DO_SET_MODE, 29, 4, 3)           # pymavlink set_mode('LOITER')
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED


def test_offboard_needs_a_setpoint_stream(rig):
    r = rig.cmd(mav.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert acks(r)[0].result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert texts(r)
    # stream position setpoints at 20 Hz sim time, then switch
    for _ in range(20):
        rig.send(mav.MAVLink_set_position_target_local_ned_message(
            0, rig.sysid, 1, 1, 2552, 0, 0, -2, 0, 0, 0, 0, 0, 0, 0, 0))
        rig.run(0.05)
    r = rig.cmd(mav.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED, texts(r)
    assert rig.vehicle.commander.mode == Mode.OFFBOARD


def test_garbage_does_not_make_a_peer_and_sysid_param(rig):
    scanner = ("127.0.0.1", 41000)
    rig.feed(b"\x00garbage\xfd\x01", addr=scanner)
    assert scanner not in rig.link.peers.addresses()
    assert rig.replies(scanner) == []
    assert rig.vehicle.params["MAV_SYS_ID"] == rig.sysid == 2


def test_qgc_connect_and_fly_sequence():
    """QGC (255/190): AUTOPILOT_VERSION, AVAILABLE_MODES / COMPONENT_METADATA requests,
    param list, mission list (count 0), then SET_MODE, 22 while disarmed, 400, 192 frame 0."""
    rig = Rig(instance=1)
    r = rig.cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert of_type(r, "AUTOPILOT_VERSION")
    for mid in (435, 397):
        assert acks(rig.cmd(mav.MAV_CMD_REQUEST_MESSAGE, mid))[0].result == mav.MAV_RESULT_UNSUPPORTED
    r = rig.cmd(mav.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1)   # not in pymavlink's common
    assert acks(r)[0].result == mav.MAV_RESULT_UNSUPPORTED
    pv = of_type(rig.send(mav.MAVLink_param_request_list_message(rig.sysid, 1)), "PARAM_VALUE")
    assert len(pv) == len(rig.vehicle.params)
    r = rig.send(mav.MAVLink_mission_request_list_message(rig.sysid, 1, 0))
    assert of_type(r, "MISSION_COUNT")[0].count == 0
    rig.run(0.5)
    assert acks(rig.cmd(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN,
                        rig.cfg["home.home_alt"] + 5))[0].result == mav.MAV_RESULT_ACCEPTED
    assert acks(rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))[0].result == mav.MAV_RESULT_ACCEPTED
    rig.run(10.0)
    assert -rig.vehicle.state.pos_ned[2] == pytest.approx(5.0, abs=0.3)
    home = rig.vehicle.home
    lat, lon, _ = home.ned_to_lla(10.0, -5.0, 0.0)
    r = rig.cmd_int(mav.MAV_CMD_DO_REPOSITION, 0, -1, 1, 0, NAN, round(lat * 1e7),
                    round(lon * 1e7), home.alt_amsl + 7.0)           # frame 0: AMSL
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    rig.run(15.0)
    assert rig.vehicle.state.pos_ned == pytest.approx((10.0, -5.0, -7.0), abs=0.3)
    r = rig.cmd_int(mav.MAV_CMD_DO_REPOSITION, 1, -1, 1, 0, NAN, round(lat * 1e7),
                    round(lon * 1e7), 7.0)                          # LOCAL_NED: not global
    assert acks(r)[0].result == mav.MAV_RESULT_DENIED and texts(r)
    rig.send(mav.MAVLink_set_mode_message(rig.sysid, 1, Mode.RTL.value))
    assert rig.vehicle.commander.mode == Mode.RTL


def test_gcs_heartbeat_and_setpoints_reach_the_failsafe(rig):
    rig.run(0.3)
    fs = rig.vehicle.failsafe
    rig.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, 8, 0, 0, 0, 3))
    assert fs.last_gcs_hb_us == rig.vehicle.t_us and fs.gcs_wall_alive
    rig.send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, 12, 0, 0, 0, 3),
             addr=("127.0.0.1", 40999))                     # another vehicle: not a GCS
    assert fs.last_gcs_hb_us == rig.vehicle.t_us
    rig.send(mav.MAVLink_set_position_target_local_ned_message(
        0, rig.sysid, 1, 1, 2552, 1, 2, -3, 0, 0, 0, 0, 0, 0, 0, 0))
    assert fs.setpoint_wall_alive
    sp = rig.vehicle.commander.offboard
    assert sp.position_ned == (1.0, 2.0, -3.0) and sp.velocity_ned is None and sp.yaw == 0.0
    # NaN in a used field: dropped, the last good setpoint stays
    rig.send(mav.MAVLink_set_position_target_local_ned_message(
        0, rig.sysid, 1, 1, 2552, NAN, 2, -3, 0, 0, 0, 0, 0, 0, 0, 0))
    assert rig.vehicle.commander.offboard is sp
    # body-frame velocity (MAVSDK set_velocity_body: frame 8, mask 1479) rotated by heading
    rig.send(mav.MAVLink_set_position_target_local_ned_message(
        0, rig.sysid, 1, 8, 1479, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0.5))
    sp = rig.vehicle.commander.offboard
    yaw = rig.vehicle.state.euler[2]
    assert sp.velocity_ned == pytest.approx((math.cos(yaw), math.sin(yaw), 0.0))
    assert sp.position_ned is None and sp.yaw is None and sp.yaw_rate == 0.5
    # attitude + thrust (mask 7) and rates (mask 128)
    rig.send(mav.MAVLink_set_attitude_target_message(0, rig.sysid, 1, 7, [1, 0, 0, 0],
                                                     0, 0, 0, 0.6))
    sp = rig.vehicle.commander.offboard
    assert sp.q_frd_ned == (1.0, 0.0, 0.0, 0.0) and sp.thrust == pytest.approx(0.6)
    rig.send(mav.MAVLink_set_attitude_target_message(0, rig.sysid, 1, 128, [NAN] * 4,
                                                     0.1, 0.2, 0.3, 0.5))
    sp = rig.vehicle.commander.offboard
    assert sp.q_frd_ned is None and sp.body_rates_frd == pytest.approx((0.1, 0.2, 0.3))
    # global setpoint (relative alt) -> local NED
    lat, lon, _ = rig.vehicle.home.ned_to_lla(4.0, -2.0, 0.0)
    rig.send(mav.MAVLink_set_position_target_global_int_message(
        0, rig.sysid, 1, 6, 0b110111111000, round(lat * 1e7), round(lon * 1e7), 5.0,
        0, 0, 0, 0, 0, 0, 0, 0))
    assert rig.vehicle.commander.offboard.position_ned == pytest.approx((4.0, -2.0, -5.0), abs=0.02)


def test_ftp_is_answered_at_once(rig):
    """No file system: MAVProxy's FTP parameter download (OpenFileRO @PARAM/param.pck) is
    NAKed FileNotFound at once, so it falls back to PARAM_REQUEST_LIST without a timeout."""
    import struct
    hdr = struct.Struct("<HBBBBBBI")
    name = b"@PARAM/param.pck"
    req = hdr.pack(7, 3, 4, len(name), 0, 0, 0, 0) + name          # seq 7, session 3, OpenFileRO
    r = rig.send(mav.MAVLink_file_transfer_protocol_message(0, rig.sysid, 1,
                                                            list(req.ljust(251, b"\0"))))
    (m,) = of_type(r, "FILE_TRANSFER_PROTOCOL")
    seq, session, opcode, size, req_op, *_ = hdr.unpack_from(bytes(m.payload))
    assert (seq, session, opcode, size, req_op, m.payload[12]) == (8, 3, 129, 1, 4, 10)
    assert (m.target_system, m.target_component) == (rig.tx.srcSystem, rig.tx.srcComponent)
    term = hdr.pack(9, 3, 1, 0, 0, 0, 0, 0)                        # TerminateSession: ACK
    (m,) = of_type(rig.send(mav.MAVLink_file_transfer_protocol_message(
        0, rig.sysid, 1, list(term.ljust(251, b"\0")))), "FILE_TRANSFER_PROTOCOL")
    assert hdr.unpack_from(bytes(m.payload))[2] == 128
    assert of_type(rig.send(mav.MAVLink_file_transfer_protocol_message(       # not for us
        0, rig.sysid + 1, 1, list(term.ljust(251, b"\0")))), "FILE_TRANSFER_PROTOCOL") == []


def test_do_set_home_here_or_at_a_position(rig):
    v = rig.vehicle
    v.model.set_state((4.0, -3.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3)  # NWU
    v.state.refresh(v.t_us)
    r = rig.cmd(mav.MAV_CMD_DO_SET_HOME, 1)                       # here
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert v.commander.home_ned == pytest.approx((4.0, 3.0, 0.0), abs=1e-6)
    rig.drain()
    rig.run(0.01)
    (h,) = of_type(rig.replies(), "HOME_POSITION")                # sent at once
    assert (h.x, h.y) == pytest.approx((4.0, 3.0), abs=1e-3)
    lat, lon, alt = v.home.ned_to_lla(-10.0, 20.0, 0.0)
    r = rig.cmd(mav.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, lon, alt)  # COMMAND_LONG: AMSL
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED   # float32 lat/lon: ~0.4 m steps
    assert v.commander.home_ned == pytest.approx((-10.0, 20.0, 0.0), abs=0.5)
    r = rig.cmd_int(mav.MAV_CMD_DO_SET_HOME, 6, x=round(lat * 1e7), y=round(lon * 1e7), z=2.0)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED                # relative: 2 m up
    assert v.commander.home_ned == pytest.approx((-10.0, 20.0, -2.0), abs=0.02)
    for p in ((0, 0, 0, 0, NAN, lon, alt), (0, 0, 0, 0, 91.0, lon, alt),
              (0, 0, 0, 0, lat, lon, math.inf)):
        r = rig.cmd(mav.MAV_CMD_DO_SET_HOME, *p)
        assert [a.result for a in acks(r)] == [mav.MAV_RESULT_DENIED], p
    assert v.commander.home_ned == pytest.approx((-10.0, 20.0, -2.0), abs=0.02)
