"""The emulator as a real process, flown with pymavlink over UDP like a script would:
discover, health, all params, arm, take off, goto, lambda 0.7 holds altitude, 1.7 refused,
mission upload/download/start to completion, motor failure, RTL, land, auto-disarm."""
import math
import struct

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode
from tests.emulator import api_port, emulator, output
from tests.mavlink_client import Client

INSTANCE = 1
SYSID = 1 + INSTANCE
HOME_LAT, HOME_LON = 47.397742, 8.545594   # configs/default.yaml
pytestmark = pytest.mark.timeout(240)


def _int_bits(v: float) -> int:
    return struct.unpack("<i", struct.pack("<f", v))[0]


@pytest.fixture(scope="module")
def flight():
    with emulator(INSTANCE, speed="10") as proc:
        c = Client(api_port(INSTANCE), SYSID)
        try:
            c.heartbeat()
            c.wait(lambda: "HEARTBEAT" in c.last, 10, wall_s=20, what="first heartbeat")
            yield c
        except BaseException:
            print(output(proc))
            raise
        finally:
            c.close()


def test_1_discovery_identity_and_health(flight):
    c = flight
    hb = c.last["HEARTBEAT"]
    assert (hb.type, hb.autopilot) == (2, 12)
    assert c.conn.mode_mapping()["LOITER"] == (29, 4, 3)       # pymavlink's px4 map
    assert c.conn.flightmode == "LOITER"                          # Hold, from custom_mode
    c.wait(lambda: "SYS_STATUS" in c.last and "GPS_RAW_INT" in c.last
           and "HOME_POSITION" in c.last, 5)
    ss = c.last["SYS_STATUS"]
    for bit in (1, 2, 4, 32, 0x10000000):
        assert ss.onboard_control_sensors_health & bit
    assert c.last["GPS_RAW_INT"].fix_type == 3
    ack = c.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack == mav.MAV_RESULT_ACCEPTED
    av = c.wait_msg("AUTOPILOT_VERSION", sim_s=2) if "AUTOPILOT_VERSION" not in c.last \
        else c.last["AUTOPILOT_VERSION"]
    assert av.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT


def test_2_download_all_params(flight):
    c = flight
    start = len(c.log)
    c.mav.param_request_list_send(SYSID, 1)

    def complete():
        pv = [m for m in c.log[start:] if m.get_type() == "PARAM_VALUE"]
        return pv and len({m.param_index for m in pv}) == pv[0].param_count and pv
    pv = c.wait(complete, 5, what="all params")
    names = {m.param_id: m for m in pv}
    assert {"MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "SYS_FAILURE_EN", "SYS_AUTOSTART",
            "SIM_MOT1_LAMBDA"} <= set(names)
    assert _int_bits(names["SYS_FAILURE_EN"].param_value) == 1


def test_3_arm_takeoff_goto(flight):
    c = flight
    assert c.command(mav.MAV_CMD_NAV_TAKEOFF) == mav.MAV_RESULT_ACCEPTED   # disarmed, as QGC
    assert c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    c.wait(c.armed, 3, what="armed")
    c.wait(lambda: c.rel_alt() > 2.3 and c.custom_mode() == Mode.HOLD.value, 30,
           what="takeoff to MIS_TAKEOFF_ALT then Hold")
    c.wait(lambda: c.landed_state() == mav.MAV_LANDED_STATE_IN_AIR, 5)
    # goto 20 m north, 10 m above home, facing east (COMMAND_INT 192, relative frame)
    lat = int((HOME_LAT + 20 / 111_132.0) * 1e7)
    r = c.command_int(mav.MAV_CMD_DO_REPOSITION, 6, -1, 1, 0, math.pi / 2,
                      lat, int(HOME_LON * 1e7), 10.0)
    assert r == mav.MAV_RESULT_ACCEPTED

    def there():
        p = c.last.get("LOCAL_POSITION_NED")
        return p and abs(p.x - 20) < 0.5 and abs(p.y) < 0.5 and abs(p.z + 10) < 0.5
    c.wait(there, 40, what="reposition")
    c.wait(lambda: abs(c.last["ATTITUDE"].yaw - math.pi / 2) < 0.1, 10, what="yaw east")


def test_4_lambda_holds_altitude_and_out_of_range_refused(flight):
    c = flight
    start = len(c.log)
    c.mav.param_set_send(SYSID, 1, b"SIM_MOT1_LAMBDA", 0.7, mav.MAV_PARAM_TYPE_REAL32)
    pv = c.wait_msg("PARAM_VALUE", lambda m: m.param_id == "SIM_MOT1_LAMBDA", 2)
    assert abs(pv.param_value - 0.7) < 1e-6
    alts = []
    t_end = c.t_ms + 8000
    while c.t_ms < t_end:
        c.pump()
        alts.append(c.rel_alt())
    assert max(abs(a - 10.0) for a in alts[len(alts) // 2:]) < 0.5, (min(alts), max(alts))
    start = len(c.log)
    c.mav.param_set_send(SYSID, 1, b"SIM_MOT1_LAMBDA", 1.7, mav.MAV_PARAM_TYPE_REAL32)
    pv = c.wait_msg("PARAM_VALUE", lambda m: m.param_id == "SIM_MOT1_LAMBDA", 2)
    assert abs(pv.param_value - 0.7) < 1e-6                       # unchanged value echoed
    c.wait(lambda: any("SIM_MOT1_LAMBDA" in m.text for m in c.log[start:]
                       if m.get_type() == "STATUSTEXT"), 2, what="refusal text")
    c.mav.param_set_send(SYSID, 1, b"SIM_MOT1_LAMBDA", 1.0, mav.MAV_PARAM_TYPE_REAL32)
    c.wait_msg("PARAM_VALUE", lambda m: m.param_id == "SIM_MOT1_LAMBDA" and m.param_value == 1.0)


def _mission_items():
    d = 1 / 111_132.0
    pts = [(0, 10.0), (15 * d, 10.0), (15 * d, 12.0)]
    items = [(2, mav.MAV_CMD_DO_CHANGE_SPEED, (1, 4.0, -1, 0), 0, 0, math.nan)]
    for dn, alt in pts:
        items.append((6, mav.MAV_CMD_NAV_WAYPOINT, (0, 1.0, 0, math.nan),
                      int((HOME_LAT + dn) * 1e7), int(HOME_LON * 1e7), alt))
    return items


def test_5_mission_upload_download_start_complete(flight):
    c = flight
    items = _mission_items()
    start = len(c.log)
    c.mav.mission_count_send(SYSID, 1, len(items), 0)
    for seq, (frame, cmd, p, x, y, z) in enumerate(items):
        c.wait_msg("MISSION_REQUEST_INT", lambda m, s=seq: m.seq == s, 2)
        c.mav.mission_item_int_send(SYSID, 1, seq, frame, cmd, 0, 1, *p, x, y, z, 0)
    ack = c.wait(lambda: next((m for m in c.log[start:] if m.get_type() == "MISSION_ACK"),
                              None), 2, what="MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_ACCEPTED
    # download and compare
    c.mav.mission_request_list_send(SYSID, 1, 0)
    cnt = c.wait_msg("MISSION_COUNT", sim_s=2)
    assert cnt.count == len(items)
    for seq, (frame, cmd, p, x, y, z) in enumerate(items):
        c.mav.mission_request_int_send(SYSID, 1, seq, 0)
        it = c.wait_msg("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s, 2)
        assert (it.frame, it.command, it.x, it.y) == (frame, cmd, x, y)
        assert (math.isnan(it.z) and math.isnan(z)) or it.z == z
    c.mav.mission_ack_send(SYSID, 1, 0, 0)
    start = len(c.log)
    c.conn.set_mode("MISSION")                  # pymavlink: 176 p1 29, p2 4, p3 4, tc 0
    c.wait(lambda: c.custom_mode() == Mode.MISSION.value, 3, what="mission mode")
    c.wait(lambda: any(m.get_type() == "MISSION_ITEM_REACHED" and m.seq == len(items) - 1
                       for m in c.log[start:]), 90, what="last item reached")
    c.wait(lambda: c.last["MISSION_CURRENT"].mission_state == 5, 5, what="mission complete")


def test_6_motor_failure_rtl_land_disarm(flight):
    c = flight
    r = c.command(mav.MAV_CMD_INJECT_FAILURE, 101, 4, 2, 0.75)  # WRONG: motor 2 at 75 %
    assert r == mav.MAV_RESULT_ACCEPTED
    c.wait(lambda: any("motor 2" in t.lower() for t in c.texts), 2, what="fault text")
    c.sleep_sim(3)
    assert c.rel_alt() > 5
    assert c.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH) == mav.MAV_RESULT_ACCEPTED
    c.wait(lambda: c.custom_mode() == Mode.RTL.value, 3)
    assert c.conn.flightmode == "RTL"
    c.wait(lambda: not c.armed(), 120, what="RTL, land and auto-disarm")
    p = c.last["LOCAL_POSITION_NED"]
    assert math.hypot(p.x, p.y) < 1.5 and abs(p.z) < 0.3
    assert c.landed_state() == mav.MAV_LANDED_STATE_ON_GROUND or c.wait(
        lambda: c.landed_state() == mav.MAV_LANDED_STATE_ON_GROUND, 3)
    # OFF / OK on the ground: lambda follows
    assert c.command(mav.MAV_CMD_INJECT_FAILURE, 101, 1, 1) == mav.MAV_RESULT_ACCEPTED
    c.mav.param_request_read_send(SYSID, 1, b"SIM_MOT1_LAMBDA", -1)
    assert c.wait_msg("PARAM_VALUE", lambda m: m.param_id == "SIM_MOT1_LAMBDA").param_value == 0.0
    assert c.command(mav.MAV_CMD_INJECT_FAILURE, 101, 0, 0) == mav.MAV_RESULT_ACCEPTED
    c.mav.param_request_read_send(SYSID, 1, b"SIM_MOT2_LAMBDA", -1)
    assert c.wait_msg("PARAM_VALUE", lambda m: m.param_id == "SIM_MOT2_LAMBDA").param_value == 1.0
