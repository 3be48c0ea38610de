"""The fault console's model (sitl/web/console.py) on a vehicle seen through
`sitl.api.VehicleView` only, with a real MAVLink node whose links write into lists: each
control goes out exactly as its MAVLink counterpart does (PARAM_VALUE broadcast,
STATUSTEXT, the vehicle's fault events), bad requests change nothing. No sockets."""
import json

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.web.console import OPS, BadRequest, VehicleConsole
from tests.mavlink_rig import Rig, StrictView, of_type, texts


@pytest.fixture
def rig():
    r = Rig(instance=1, strict=True)
    r.run(0.2)
    r.drain()
    r.vc = VehicleConsole(r.node.vehicle, r.node, speed=2.0)
    assert isinstance(r.vc.v, StrictView)
    return r


def _lam(rig, i):
    return rig.vehicle.params[f"SIM_MOT{i}_LAMBDA"]


def test_state_and_geo_are_json_of_the_view(rig):
    s = rig.vc.state()
    assert json.loads(json.dumps(s)) == s
    assert s["type"] == "state" and s["sysid"] == 2 and s["mode"] and s["armed"] is False
    assert s["lam"] == [1.0] * 4 and s["lam_set"] == [1.0] * 4
    d = rig.vehicle.diagnosis       # the motor estimator's belief, as the view gives it
    assert s["lam_hat"] == (None if d is None else [round(x, 3) for x in d.lam_hat])
    assert s["landed"] == "ON_GROUND" and s["speed"] == 2.0 and len(s["f_cmd"]) == 4
    g = rig.vc.geo()
    assert g["type"] == "geo" and g["waypoints"] == [] and g["home"] == [0.0, 0.0]


def test_lambda_is_a_param_set_broadcast_as_a_gcs_would_see_it(rig):
    ok, text = rig.vc.request({"op": "lambda", "motor": 1, "value": 0.5})
    assert ok and "SIM_MOT1_LAMBDA = 0.5" in text
    assert _lam(rig, 1) == 0.5
    web = [(m.param_id, m.param_value) for m in of_type(rig.all_sent(), "PARAM_VALUE")]
    rig.drain()   # the same write from a GCS (motor 2): the same frames go out
    rig.feed(rig.frame(mav.MAVLink_param_set_message(rig.sysid, 1, b"SIM_MOT2_LAMBDA", 0.5,
                                                     mav.MAV_PARAM_TYPE_REAL32)))
    gcs = [(m.param_id, m.param_value) for m in of_type(rig.all_sent(), "PARAM_VALUE")]
    assert web and [("SIM_MOT2_LAMBDA", v) for _, v in web] == gcs
    assert set(web) == {("SIM_MOT1_LAMBDA", 0.5)}
    rig.run(0.01)
    assert rig.vehicle.state.lam[0] == 0.5
    assert any(e["kind"] == "fault" and e["data"].get("motor") == 1 for e in rig.vc.events)


def test_out_of_range_lambda_refused_and_nothing_changes(rig):
    for value in (1.5, -0.1):
        ok, text = rig.vc.request({"op": "lambda", "motor": 2, "value": value})
        assert not ok and "refused" in text
    assert _lam(rig, 2) == 1.0
    assert not of_type(rig.all_sent(), "PARAM_VALUE")
    said = set(texts(rig.all_sent()))                # what every GCS was told
    assert said == {"SIM_MOT2_LAMBDA: 1.5 is above the maximum 1",
                    "SIM_MOT2_LAMBDA: -0.1 is below the minimum 0"}


@pytest.mark.parametrize("req", [
    {"op": "fly"}, {"op": None}, {}, {"op": "lambda", "motor": 5, "value": 0.5},
    {"op": "lambda", "motor": True, "value": 0.5}, {"op": "lambda", "motor": 1, "value": "x"},
    {"op": "lambda", "motor": 1}, {"op": "glitch", "motor": 1, "duration": None},
    {"op": "sensor", "sensor": "lidar", "failure": "off"},
    {"op": "sensor", "sensor": "gps", "failure": "melt"}, {"op": "takeoff", "alt": -3},
])
def test_malformed_requests_refused_before_anything_is_done(rig, req):
    with pytest.raises(BadRequest):
        rig.vc.request(req)
    assert [_lam(rig, i) for i in range(1, 5)] == [1.0] * 4
    assert not rig.all_sent() and not rig.vehicle.armed


def test_glitch_is_inject_failure_with_duration(rig):
    ok, text = rig.vc.request({"op": "glitch", "motor": 3, "duration": 0.2})
    assert ok and text == "motor 3 glitch 0.2 s: ACCEPTED"
    assert _lam(rig, 3) == 0.0
    rig.run(0.3)
    assert _lam(rig, 3) == 1.0
    kinds = [(e["kind"], e["text"]) for e in rig.vc.events]
    assert ("fault", "motor 3 effectiveness 0.00") in kinds
    assert ("fault", "motor 3 effectiveness cleared") in kinds


def test_inject_failure_disabled_is_refused_with_the_reason(rig):
    rig.vehicle.params.set("SYS_FAILURE_EN", 0)
    ok, text = rig.vc.request({"op": "motor_off", "motor": 1})
    assert not ok and "DENIED" in text and "SYS_FAILURE_EN" in text
    assert _lam(rig, 1) == 1.0


def test_commands_go_through_the_table(rig):
    ok, text = rig.vc.request({"op": "arm"})
    assert ok and text == "arm: ACCEPTED" and rig.vehicle.armed
    ok, text = rig.vc.request({"op": "takeoff", "alt": 3.0})
    assert ok, text
    rig.run(6.0)
    assert rig.vehicle.mode.name == "HOLD" and -rig.vehicle.state.pos_ned[2] > 2.5
    for op, mode in (("land", "LAND"), ("hold", "HOLD"), ("rtl", "RTL")):
        ok, text = rig.vc.request({"op": op})
        assert ok, text
        rig.run(0.1)
        assert rig.vehicle.mode.name == mode


def test_not_yet_modelled_controls_answer_as_the_vehicle_does(rig):
    # wind parameters and sensor failures: refused by the same paths until issue 13 lands
    ok, text = rig.vc.request({"op": "wind", "speed": 5.0, "dir": 90.0})
    if not ok:
        assert "unknown parameter" in text
    ok, text = rig.vc.request({"op": "sensor", "sensor": "gps", "failure": "off"})
    if not ok:
        assert "UNSUPPORTED" in text


def test_the_page_sends_only_requests_the_console_knows():
    import re
    from pathlib import Path
    js = (Path(__file__).resolve().parent.parent / "sitl/web/static/console.js").read_text()
    html = js + (Path(__file__).resolve().parent.parent / "sitl/web/static/index.html").read_text()
    sent = set(re.findall(r'send\("(\w+)"', js)) | set(re.findall(r'data-op="(\w+)"', html))
    assert sent and sent <= set(OPS) | {"select"}, sent - set(OPS)
    assert set(OPS) <= sent | {"select"}, set(OPS) - sent   # every control has its button


def test_at_max_speed_the_tabs_keep_within_their_cpu_share(rig):
    import time

    from sitl.web.server import MAX_SHARE, ConsoleServer
    srv = ConsoleServer([(rig.node.vehicle, rig.node)], None, 8188)
    srv.tabs = {object(), object()}                     # two tabs open
    # the process got 20 % of a core over the last second; a frame costs 1 ms
    srv._cpu_mark = (time.monotonic() - 1.0, time.process_time() - 0.2, 0.2)
    period = srv._period(0.001)
    assert period == pytest.approx(2 * 0.001 / (MAX_SHARE * 0.2), rel=0.05)
    assert 2 * 0.001 / period <= MAX_SHARE * 0.2 * 1.05    # the tabs' CPU per wall second
    cheap = ConsoleServer([(rig.node.vehicle, rig.node)], None, 8189)
    cheap.tabs = {object()}
    assert cheap._period(1e-5) == pytest.approx(1 / 30)   # never above 30 Hz
    realtime = ConsoleServer([(rig.node.vehicle, rig.node)], 1.0, 8189)
    realtime.tabs = {object()}
    assert realtime._period(0.01) == pytest.approx(1 / 30)  # real time: the sim sleeps anyway
