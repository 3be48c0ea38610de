"""Mission protocol: upload / download / clear / set current / progress, bytes in / out."""
import math

import pytest
from pymavlink.dialects.v20 import common as mav

from tests.mavlink_rig import Rig, acks, of_type, texts

NAN = math.nan


@pytest.fixture
def rig():
    return Rig(instance=1)


def _items(rig, n_wp=2):
    lat0, lon0 = rig.cfg["home.home_lat"], rig.cfg["home.home_lon"]
    out = [mav.MAVLink_mission_item_int_message(
        rig.sysid, 1, 0, 6, mav.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0, NAN,
        int(lat0 * 1e7), int(lon0 * 1e7), 5.0, 0)]
    out.append(mav.MAVLink_mission_item_int_message(
        rig.sysid, 1, 1, 2, mav.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1, 3.0, -1, 0, 0, 0,
        NAN, 0))
    for k in range(n_wp):
        out.append(mav.MAVLink_mission_item_int_message(
            rig.sysid, 1, 1 + k, 6, mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 1.0, 0, NAN,
            int((lat0 + 5e-5 * (k + 1)) * 1e7), int(lon0 * 1e7), 5.0, 0))
    for i, m in enumerate(out):
        m.seq = i
    return out


def upload(rig, items):
    r = rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, len(items), 0))
    for it in items:
        req = of_type(r, "MISSION_REQUEST_INT")
        assert req and req[-1].seq == it.seq, [m.get_type() for m in r]
        r = rig.send(it)
    return r


def test_upload_download_exact_echo(rig):
    items = _items(rig)
    r = upload(rig, items)
    ack = of_type(r, "MISSION_ACK")
    assert [a.type for a in ack] == [mav.MAV_MISSION_ACCEPTED]
    assert (ack[0].target_system, ack[0].target_component) == (255, 190)
    r = rig.send(mav.MAVLink_mission_request_list_message(rig.sysid, 1, 0))
    assert of_type(r, "MISSION_COUNT")[0].count == len(items)
    for it in items:
        got = of_type(rig.send(mav.MAVLink_mission_request_int_message(rig.sysid, 1, it.seq, 0)),
                      "MISSION_ITEM_INT")[0]
        for f in ("seq", "frame", "command", "autocontinue", "x", "y", "param1", "param2", "param3"):
            assert getattr(got, f) == getattr(it, f), f
        for f in ("param4", "z"):
            a, b = getattr(got, f), getattr(it, f)
            assert (math.isnan(a) and math.isnan(b)) or a == b, f
    # retried request for the same seq: answered again (stateless)
    again = rig.send(mav.MAVLink_mission_request_int_message(rig.sysid, 1, 1, 0))
    assert of_type(again, "MISSION_ITEM_INT")[0].seq == 1
    bad = rig.send(mav.MAVLink_mission_request_int_message(rig.sysid, 1, 99, 0))
    assert of_type(bad, "MISSION_ACK")[0].type == mav.MAV_MISSION_INVALID_SEQUENCE


def test_retransmitted_and_out_of_order_items_re_request(rig):
    items = _items(rig)
    r = rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, len(items), 0))
    r = rig.send(items[0])
    assert of_type(r, "MISSION_REQUEST_INT")[0].seq == 1
    r = rig.send(items[0])                          # duplicate
    assert of_type(r, "MISSION_REQUEST_INT")[0].seq == 1
    r = rig.send(items[2])                          # skipped ahead
    assert of_type(r, "MISSION_REQUEST_INT")[0].seq == 1
    for it in items[1:]:
        r = rig.send(it)
    assert of_type(r, "MISSION_ACK")[0].type == mav.MAV_MISSION_ACCEPTED


def test_last_item_resent_after_lost_ack_is_acked_again(rig):
    """PX4: a client that missed the final MISSION_ACK resends the last item and gets the
    ACK again (else MAVSDK/QGC report a failed upload of a stored mission)."""
    items = _items(rig)
    r = upload(rig, items)
    assert of_type(r, "MISSION_ACK")[0].type == mav.MAV_MISSION_ACCEPTED
    r = rig.send(items[-1])                         # the ACK was lost: resent
    ack = of_type(r, "MISSION_ACK")
    assert len(ack) == 1 and ack[0].type == mav.MAV_MISSION_ACCEPTED
    assert not of_type(rig.send(items[0]), "MISSION_ACK")   # not the last item: ignored
    assert not of_type(rig.send(items[-1], addr=("127.0.0.1", 40001)), "MISSION_ACK")
    r = rig.send(mav.MAVLink_mission_clear_all_message(rig.sysid, 1, 0))
    assert not of_type(rig.send(items[-1]), "MISSION_ACK")  # forgotten after a clear


def test_unsupported_item_refused_with_reason(rig):
    items = _items(rig)
    items[1].command = mav.MAV_CMD_NAV_LOITER_TURNS  # PX4 refuses it (unsupported)
    r = rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, len(items), 0))
    r = rig.send(items[0])
    r = rig.send(items[1])
    ack = of_type(r, "MISSION_ACK")
    assert ack and ack[0].type != mav.MAV_MISSION_ACCEPTED
    assert texts(r)
    # the previously stored mission (none) is unchanged
    r = rig.send(mav.MAVLink_mission_request_list_message(rig.sysid, 1, 0))
    assert of_type(r, "MISSION_COUNT")[0].count == 0


@pytest.mark.parametrize("as_float, lat", [(True, 1e30), (False, 1_000_000_000)])
def test_positioned_item_out_of_range_refused(rig, as_float, lat):
    """A takeoff with lat/lon outside the globe (or outside int32 as a float MISSION_ITEM)
    is refused at upload, so a stored mission can always be echoed back."""
    lon = rig.cfg["home.home_lon"]
    if as_float:
        it = mav.MAVLink_mission_item_message(rig.sysid, 1, 0, 6, mav.MAV_CMD_NAV_TAKEOFF,
                                              0, 1, 0, 0, 0, NAN, lat, lon, 5.0, 0)
    else:
        it = mav.MAVLink_mission_item_int_message(rig.sysid, 1, 0, 6, mav.MAV_CMD_NAV_TAKEOFF,
                                                  0, 1, 0, 0, 0, NAN, lat, int(lon * 1e7),
                                                  5.0, 0)
    rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, 1, 0))
    ack = of_type(rig.send(it), "MISSION_ACK")
    assert ack and ack[0].type != mav.MAV_MISSION_ACCEPTED
    r = rig.send(mav.MAVLink_mission_request_list_message(rig.sysid, 1, 0))
    assert of_type(r, "MISSION_COUNT")[0].count == 0
    assert not rig.node._errors


def test_unknown_mission_type_unsupported(rig):
    for mt in (3, 254):    # fence (1) and rally (2): tests/test_geo_protocol.py
        r = rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, 3, mt))
        ack = of_type(r, "MISSION_ACK")
        assert ack[0].type == mav.MAV_MISSION_UNSUPPORTED and ack[0].mission_type == mt


def test_count_zero_and_clear(rig):
    upload(rig, _items(rig))
    r = rig.send(mav.MAVLink_mission_clear_all_message(rig.sysid, 1, 0))
    assert of_type(r, "MISSION_ACK")[0].type == mav.MAV_MISSION_ACCEPTED
    r = rig.send(mav.MAVLink_mission_request_list_message(rig.sysid, 1, 0))
    assert of_type(r, "MISSION_COUNT")[0].count == 0
    r = rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, 0, 0))
    assert of_type(r, "MISSION_ACK")[0].type == mav.MAV_MISSION_ACCEPTED


def test_set_current_confirmed_by_mission_current(rig):
    upload(rig, _items(rig))
    r = rig.send(mav.MAVLink_mission_set_current_message(rig.sysid, 1, 2))
    mc = of_type(r, "MISSION_CURRENT")
    assert mc and mc[0].seq == 2 and mc[0].total == 4
    r = rig.cmd(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 1)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED
    assert of_type(r, "MISSION_CURRENT")[0].seq == 1


def test_stalled_upload_is_re_requested_then_cancelled(rig, monkeypatch):
    import sitl.mavlink.mission_proto as mp
    t = [1000.0]
    monkeypatch.setattr(mp.time, "monotonic", lambda: t[0])
    items = _items(rig)
    rig.send(mav.MAVLink_mission_count_message(rig.sysid, 1, len(items), 0))
    rig.drain()
    t[0] += 0.6
    rig.node.poll()
    assert of_type(rig.replies(), "MISSION_REQUEST_INT")[0].seq == 0
    for _ in range(mp.MAX_RETRIES + 1):
        t[0] += 0.6
        rig.node.poll()
    assert of_type(rig.replies(), "MISSION_ACK")[-1].type == mav.MAV_MISSION_OPERATION_CANCELLED


def test_mission_flies_and_reports_progress(rig):
    upload(rig, _items(rig, n_wp=1))
    rig.run(1.0)
    r = rig.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED, texts(r)
    r = rig.cmd(mav.MAV_CMD_MISSION_START, 0, 0)
    assert acks(r)[0].result == mav.MAV_RESULT_ACCEPTED, texts(r)
    rig.drain()
    for _ in range(60):
        rig.run(1.0)
        if rig.vehicle.commander.mission_state == 5:
            break
    sent = rig.replies()
    reached = [m.seq for m in of_type(sent, "MISSION_ITEM_REACHED")]
    assert reached and reached[-1] == 2 and reached == sorted(set(reached)), reached
    assert of_type(sent, "MISSION_CURRENT")[-1].mission_state == 5
