"""Issue 11 on the wire, bytes in and out (no sockets): fence and rally uploads (all or
nothing, the MAV_MISSION_RESULT of the field at fault, a STATUSTEXT naming the item),
downloads echoing the items, clears (per type and ALL), DO_ORBIT (COMMAND_LONG and
COMMAND_INT, NaN centre), ORBIT_EXECUTION_STATUS while orbiting, FOLLOW_TARGET into
Follow Target, FENCE_STATUS and the SYS_STATUS fence bits."""
import math

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode
from tests.geo_helpers import circle, polygon, rally, renumber, return_point
from tests.mavlink_rig import Rig, acks, of_type, texts

NAN = math.nan
FENCE, RALLY = mav.MAV_MISSION_TYPE_FENCE, mav.MAV_MISSION_TYPE_RALLY
SQUARE = [(-20.0, -20.0), (30.0, -20.0), (30.0, 20.0), (-20.0, 20.0)]


@pytest.fixture
def rig():
    return Rig(instance=1, strict=True)


def _msg(rig, it):
    return mav.MAVLink_mission_item_int_message(
        rig.sysid, 1, it.seq, it.frame, it.command, 0, 1, it.param1, it.param2, it.param3,
        it.param4, it.x, it.y, it.z, it.mission_type)


def upload(rig, items, mt):
    """Upload; return (the MISSION_ACK, every message received)."""
    got = rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, len(items), mt))
    seen = list(got)
    for it in items:
        ack = of_type(got, "MISSION_ACK")
        if ack:
            return ack[0], seen
        req = of_type(got, "MISSION_REQUEST_INT")
        assert req and req[-1].seq == it.seq and req[-1].mission_type == mt
        got = rig.send(_msg(rig, it))
        seen += got
    return of_type(got, "MISSION_ACK")[0], seen


def download(rig, mt):
    n = of_type(rig.send(mav.MAVLink_mission_request_list_message(rig.sysid, 1, mt)),
                "MISSION_COUNT")[0]
    assert n.mission_type == mt
    out = []
    for i in range(n.count):
        out += of_type(rig.send(mav.MAVLink_mission_request_int_message(rig.sysid, 1, i, mt)),
                       "MISSION_ITEM_INT")
    return out


def _fence(rig):
    h = rig.vehicle.home
    return renumber(polygon(h, SQUARE) + [circle(h, 0, 0, 5.0, inclusion=False),
                                          circle(h, 0, 0, 200.0), return_point(h, 1, 1)])


def test_fence_upload_download_clear(rig):
    items = _fence(rig)
    ack, _ = upload(rig, items, FENCE)
    assert ack.type == mav.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
    down = download(rig, FENCE)
    assert [(m.command, m.param1, m.x, m.y) for m in down] == \
        [(it.command, it.param1, it.x, it.y) for it in items]
    assert all(m.mission_type == FENCE for m in down)
    assert download(rig, 0) == []                       # the mission is another store
    fs = of_type(rig.send(mav.MAVLink_command_long_message(
        rig.sysid, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, mav.MAVLINK_MSG_ID_FENCE_STATUS,
        0, 0, 0, 0, 0, 0)), "FENCE_STATUS")
    assert fs and fs[0].breach_status == 0 and fs[0].breach_count == 0
    r = rig.send(mav.MAVLink_mission_clear_all_message(rig.sysid, 1, FENCE))
    assert of_type(r, "MISSION_ACK")[0].type == mav.MAV_MISSION_ACCEPTED
    assert download(rig, FENCE) == []


@pytest.mark.parametrize("what,code,named", [
    ("2 vertices", mav.MAV_MISSION_INVALID_PARAM1, "at least 3 vertices"),
    ("crossing", mav.MAV_MISSION_INVALID, "crosses itself"),
    ("radius 0", mav.MAV_MISSION_INVALID_PARAM1, "radius"),
    ("NaN radius", mav.MAV_MISSION_INVALID_PARAM1, "param1"),
    ("NaN altitude", mav.MAV_MISSION_INVALID_PARAM7, "altitude"),
    ("latitude", mav.MAV_MISSION_INVALID_PARAM5_X, "latitude"),
])
def test_bad_fences_refused_and_the_stored_one_kept(rig, what, code, named):
    good = _fence(rig)
    assert upload(rig, good, FENCE)[0].type == mav.MAV_MISSION_ACCEPTED
    h = rig.vehicle.home
    if what == "2 vertices":
        bad = renumber(polygon(h, SQUARE[:2]))
    elif what == "crossing":
        bad = renumber(polygon(h, [(0, 0), (10, 10), (10, 0), (0, 10)]))
    elif what == "radius 0":
        bad = renumber([circle(h, 0, 0, 50.0), circle(h, 0, 0, 0.0)])
    elif what == "NaN radius":
        bad = renumber([circle(h, 0, 0, NAN)])
    elif what == "NaN altitude":
        bad = renumber([circle(h, 0, 0, 10.0)])
        bad[0].z = NAN
    else:
        bad = renumber([circle(h, 0, 0, 10.0)])
        bad[0].x = 91 * 10 ** 7
    ack, seen = upload(rig, bad, FENCE)
    assert ack.type == code and ack.mission_type == FENCE, (what, ack)
    said = " ".join(texts(seen))
    assert "Geofence" in said and "item " in said and named in said, said
    assert len(download(rig, FENCE)) == len(good)       # never half an upload


def test_rally_upload_download_and_out_of_range(rig):
    h = rig.vehicle.home
    items = renumber([rally(h, 40, 0), rally(h, -40, 10, alt=15.0)])
    assert upload(rig, items, RALLY)[0].type == mav.MAV_MISSION_ACCEPTED
    down = download(rig, RALLY)
    assert [(m.x, m.y, m.z, m.command) for m in down] == \
        [(it.x, it.y, it.z, 5100) for it in items]
    bad = renumber([rally(h, 10, 0), rally(h, 20, 0)])
    bad[1].y = 181 * 10 ** 7
    ack, seen = upload(rig, bad, RALLY)
    assert ack.type == mav.MAV_MISSION_INVALID_PARAM6_Y
    assert any("item 1" in t and "longitude" in t for t in texts(seen))
    assert len(download(rig, RALLY)) == 2
    r = rig.send(mav.MAVLink_mission_clear_all_message(rig.sysid, 1, mav.MAV_MISSION_TYPE_ALL))
    assert of_type(r, "MISSION_ACK")[0].type == mav.MAV_MISSION_ACCEPTED
    assert download(rig, RALLY) == [] and download(rig, FENCE) == []


def _fly(rig, alt=10.0):
    assert acks(rig.cmd(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt))[0].result == 0
    assert acks(rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))[0].result == 0
    rig.run(12.0)
    assert rig.vehicle.mode == Mode.HOLD


def test_orbit_command_status_and_heartbeat(rig):
    v = rig.vehicle
    r = rig.cmd(mav.MAV_CMD_DO_ORBIT, 15.0, 3.0, 0, NAN, NAN, NAN, NAN)
    assert acks(r)[0].result == mav.MAV_RESULT_TEMPORARILY_REJECTED      # on the ground
    _fly(rig)
    rig.drain()
    rig.run(1.0)
    assert not of_type(rig.all_sent(), "ORBIT_EXECUTION_STATUS")         # not orbiting
    n0, e0, _ = v.state.pos_ned
    # COMMAND_INT as MAVSDK sends it: NaN lat/lon as INT32_MIN, altitude AMSL, frame "relative"
    r = rig.cmd_int(mav.MAV_CMD_DO_ORBIT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, 15.0, 3.0, 0,
                    NAN, -(1 << 31), -(1 << 31), v.home.alt_amsl + 12.0)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert v.mode == Mode.ORBIT
    rig.drain()
    rig.run(2.0)
    sent = rig.replies()
    hb = of_type(sent, "HEARTBEAT")[-1]
    assert hb.custom_mode == (3 << 16) | (1 << 24)                       # POSCTL.ORBIT
    st = of_type(sent, "ORBIT_EXECUTION_STATUS")
    hz = rig.node.streams.rate_hz(rig.link, "ORBIT_EXECUTION_STATUS")
    assert hz > 0 and abs(len(st) - 2.0 * hz) <= 2                       # at its rate
    lat, lon, _ = v.home.ned_to_lla(n0, e0, 0.0)
    assert st[-1].radius == 15.0 and abs(st[-1].x - lat * 1e7) < 2
    assert abs(st[-1].y - lon * 1e7) < 2 and abs(st[-1].z - (v.home.alt_amsl + 12.0)) < 1e-3
    # COMMAND_LONG: a new centre 20 m north, counter-clockwise
    lat2, lon2, _ = v.home.ned_to_lla(n0 + 20.0, e0, 0.0)
    r = rig.cmd(mav.MAV_CMD_DO_ORBIT, -10.0, NAN, NAN, NAN, lat2, lon2, NAN)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    rig.drain()
    rig.run(0.5)
    st = of_type(rig.all_sent(), "ORBIT_EXECUTION_STATUS")[-1]
    assert st.radius == -10.0 and abs(st.x - lat2 * 1e7) < 50    # float32 in COMMAND_LONG
    for bad in ((0.2,), (15.0, 1.0, 9)):
        r = rig.cmd(mav.MAV_CMD_DO_ORBIT, *bad)
        assert acks(r)[0].result == mav.MAV_RESULT_DENIED
    assert v.mode == Mode.ORBIT


def test_follow_target_message_and_mode(rig):
    v = rig.vehicle
    _fly(rig)
    assert v.params.set("FLW_TGT_DST", 5.0) is None
    lat, lon, _ = v.home.ned_to_lla(20.0, 0.0, 0.0)
    for k in range(40):
        tlat, tlon, _ = v.home.ned_to_lla(20.0 + 0.2 * k, 0.0, 0.0)
        rig.send(mav.MAVLink_follow_target_message(
            k * 100, 1, int(tlat * 1e7), int(tlon * 1e7), v.home.alt_amsl, [2.0, 0, 0],
            [NAN] * 3, [1, NAN, NAN, NAN], [NAN] * 3, [NAN] * 3, 0))
        if k == 0:
            r = rig.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 8)
            assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
        rig.run(0.1)
    assert v.mode == Mode.FOLLOW_TARGET
    hb = rig.vehicle.mode.value
    assert hb == (4 << 16) | (8 << 24)
    n, e, _ = v.state.pos_ned
    assert n > 5.0                                     # flying after the target
    # garbage is counted, never followed
    rig.send(mav.MAVLink_follow_target_message(0, 1, 0, 0, NAN, [0] * 3, [0] * 3,
                                               [1, 0, 0, 0], [0] * 3, [0] * 3, 0))
    assert rig.vehicle.commander.geo.target.n > 20.0


def test_sys_status_fence_bits_on_breach(rig):
    v = rig.vehicle
    _fly(rig)
    h = v.home
    assert upload(rig, renumber(polygon(h, SQUARE)), FENCE)[0].type == 0
    ss = of_type(rig.send(mav.MAVLink_command_long_message(
        rig.sysid, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, mav.MAVLINK_MSG_ID_SYS_STATUS,
        0, 0, 0, 0, 0, 0)), "SYS_STATUS")[0]
    bit = mav.MAV_SYS_STATUS_GEOFENCE
    assert ss.onboard_control_sensors_present & bit and ss.onboard_control_sensors_health & bit
    v.params.set("GF_PREDICT", 0)
    lat, lon, _ = h.ned_to_lla(60.0, 0.0, 0.0)
    rig.cmd(mav.MAV_CMD_DO_REPOSITION, -1, 0, 0, NAN, lat, lon, NAN)
    rig.drain()
    rig.run(15.0)
    sent = rig.all_sent()
    ss = of_type(sent, "SYS_STATUS")[-1]
    assert not ss.onboard_control_sensors_health & bit
    fs = of_type(sent, "FENCE_STATUS")[-1]
    assert fs.breach_status == 1 and fs.breach_count == 1 and fs.breach_type == 3
    assert any("Geofence breached" in t for t in texts(sent))
