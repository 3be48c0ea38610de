"""Parameter protocol (PX4 bytewise encoding), bytes in / bytes out, no sockets."""
import math

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.codec import float_to_int_bytewise, int_to_float_bytewise
from sitl.params import MAV_PARAM_TYPE_INT32 as INT32, MAV_PARAM_TYPE_REAL32 as REAL32
from tests.mavlink_rig import Rig, of_type, texts


@pytest.fixture
def rig():
    return Rig(instance=1)


def _pv(msgs):
    return of_type(msgs, "PARAM_VALUE")


def test_list_sends_every_param_with_stable_indices(rig):
    store = rig.vehicle.params
    out = _pv(rig.send(mav.MAVLink_param_request_list_message(rig.sysid, 1)))
    assert len(out) == len(store) > 20
    assert sorted(m.param_index for m in out) == list(range(len(store)))
    assert {m.param_count for m in out} == {len(store)}
    by_name = {m.param_id: m for m in out}
    for name in ("MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "SYS_FAILURE_EN", "SYS_AUTOSTART",
                 "SIM_MOT1_LAMBDA", "SIM_MOT4_LAMBDA"):
        assert name in by_name, name
    f = by_name["SYS_FAILURE_EN"]
    assert f.param_type == INT32
    assert float_to_int_bytewise(f.param_value) == 1          # bytewise, default 1
    lam = by_name["SIM_MOT1_LAMBDA"]
    assert lam.param_type == REAL32 and lam.param_value == 1.0
    # a second listing (after the per-peer interval) has the same indices
    rig.node.param_list_sent.clear()
    again = _pv(rig.send(mav.MAVLink_param_request_list_message(rig.sysid, 1)))
    assert [(m.param_id, m.param_index) for m in again] == [(m.param_id, m.param_index) for m in out]


def test_list_flood_is_answered_a_few_times_per_peer_and_second(rig):
    from sitl.mavlink import params_proto
    n = len(rig.vehicle.params)
    req = mav.MAVLink_param_request_list_message(rig.sysid, 1)
    rig.node.param_list_sent.clear()
    flood = [m for _ in range(50) for m in _pv(rig.send(req))]
    assert len(flood) == params_proto.LIST_MAX_PER_S * n    # 50 requests, 5 lists
    other = _pv(rig.send(req, addr=("127.0.0.1", 40999)))
    assert len(other) == n                       # another peer has its own budget
    key = next(k for k in rig.node.param_list_sent if k[1] != ("127.0.0.1", 40999))
    t0, k = rig.node.param_list_sent[key]
    rig.node.param_list_sent[key] = (t0 - 1.0, k)  # a second later
    assert len(_pv(rig.send(req))) == n          # listed again
    i = rig.vehicle.params.index("SIM_MOT2_LAMBDA")
    read = mav.MAVLink_param_request_read_message(rig.sysid, 1, b"", i)
    assert all(len(_pv(rig.send(read))) == 1 for _ in range(20))  # reads are never limited


def test_read_by_index_and_by_name(rig):
    store = rig.vehicle.params
    i = store.index("SIM_MOT2_LAMBDA")
    by_idx = _pv(rig.send(mav.MAVLink_param_request_read_message(rig.sysid, 1, b"", i)))
    assert [(m.param_id, m.param_index) for m in by_idx] == [("SIM_MOT2_LAMBDA", i)]
    # index >= 0 wins over the name
    by_idx2 = _pv(rig.send(mav.MAVLink_param_request_read_message(rig.sysid, 1, b"SYS_AUTOSTART", i)))
    assert by_idx2[0].param_id == "SIM_MOT2_LAMBDA"
    by_name = _pv(rig.send(mav.MAVLink_param_request_read_message(rig.sysid, 1, b"SYS_AUTOSTART", -1)))
    assert by_name[0].param_id == "SYS_AUTOSTART" and by_name[0].param_index == store.index("SYS_AUTOSTART")
    assert _pv(rig.send(mav.MAVLink_param_request_read_message(rig.sysid, 1, b"NO_SUCH", -1))) == []
    assert _pv(rig.send(mav.MAVLink_param_request_read_message(rig.sysid, 1, b"", 10000))) == []
    # nothing at all goes out for a bad read: no STATUSTEXT to every GCS per stranger's request
    assert rig.send(mav.MAVLink_param_request_read_message(rig.sysid, 1, b"", 10001)) == []


def test_set_lambda_applies_next_step_and_refuses_out_of_range(rig):
    out = rig.send(mav.MAVLink_param_set_message(rig.sysid, 1, b"SIM_MOT1_LAMBDA", 0.7, REAL32))
    pv = _pv(out)
    assert pv and math.isclose(pv[0].param_value, 0.7, rel_tol=1e-6)
    rig.run(0.01)
    assert math.isclose(rig.vehicle.state.lam[0], 0.7, rel_tol=1e-6)
    out = rig.send(mav.MAVLink_param_set_message(rig.sysid, 1, b"SIM_MOT1_LAMBDA", 1.7, REAL32))
    pv = _pv(out)
    assert pv and math.isclose(pv[0].param_value, 0.7, rel_tol=1e-6)   # unchanged value echoed
    assert math.isclose(rig.vehicle.params["SIM_MOT1_LAMBDA"], 0.7, rel_tol=1e-6)
    assert any("SIM_MOT1_LAMBDA" in t and "maximum" in t for t in texts(out))
    for bad in (math.nan, math.inf, -math.inf, -0.1):
        out = rig.send(mav.MAVLink_param_set_message(rig.sysid, 1, b"SIM_MOT1_LAMBDA", bad, REAL32))
        assert math.isclose(_pv(out)[0].param_value, 0.7, rel_tol=1e-6), bad
        assert texts(out), bad


def test_set_int_bytewise_and_wrong_type(rig):
    out = rig.send(mav.MAVLink_param_set_message(rig.sysid, 1, b"SYS_FAILURE_EN",
                                                 int_to_float_bytewise(0), INT32))
    assert float_to_int_bytewise(_pv(out)[0].param_value) == 0
    assert rig.vehicle.params["SYS_FAILURE_EN"] == 0
    # REAL32 for an INT32 param: refused, unchanged value echoed with its true type
    out = rig.send(mav.MAVLink_param_set_message(rig.sysid, 1, b"SYS_FAILURE_EN", 1.0, REAL32))
    pv = _pv(out)[0]
    assert pv.param_type == INT32 and float_to_int_bytewise(pv.param_value) == 0
    assert rig.vehicle.params["SYS_FAILURE_EN"] == 0
    assert any("type" in t for t in texts(out))
    # out of range int (2) refused
    out = rig.send(mav.MAVLink_param_set_message(rig.sysid, 1, b"SYS_FAILURE_EN",
                                                 int_to_float_bytewise(2), INT32))
    assert float_to_int_bytewise(_pv(out)[0].param_value) == 0


def test_unknown_and_wrong_target_param_set(rig):
    out = rig.send(mav.MAVLink_param_set_message(rig.sysid, 1, b"NOPE", 1.0, REAL32))
    assert _pv(out) == [] and texts(out)
    out = rig.send(mav.MAVLink_param_set_message(rig.sysid + 50, 1, b"SIM_MOT1_LAMBDA", 0.5, REAL32))
    assert out == [] and rig.vehicle.params["SIM_MOT1_LAMBDA"] == 1.0
    out = rig.send(mav.MAVLink_param_request_list_message(rig.sysid, 99))
    assert out == []


def test_accepted_set_is_broadcast_to_all_links(rig):
    rig.drain()
    rig.feed(rig.frame(mav.MAVLink_param_set_message(rig.sysid, 1, b"SIM_MOT3_LAMBDA", 0.5, REAL32)))
    gcs = [m for m in rig.all_sent("gcs") if m.get_type() == "PARAM_VALUE"]
    assert gcs and gcs[0].param_id == "SIM_MOT3_LAMBDA"
