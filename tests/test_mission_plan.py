"""QGroundControl .plan files (sitl/scenario/plan.py) and the scenario's `mission: {plan}`
and `photos` expectation: no emulator, no sockets."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from sitl.scenario.expect_extra import check_photos
from sitl.scenario.plan import PlanError, load_plan
from sitl.scenario.schema import validate_scenario
from sitl.scenario.validate import ScenarioError

REPO = Path(__file__).resolve().parent.parent


def _plan(tmp_path, mission_items, fence=None, rally=None):
    doc = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
           "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "hoverSpeed": 4,
                       "plannedHomePosition": [47.397742, 8.545594, 488.0],
                       "items": mission_items},
           "geoFence": fence or {"version": 2, "polygons": [], "circles": []},
           "rallyPoints": rally or {"version": 2, "points": []}}
    p = tmp_path / "t.plan"
    p.write_text(json.dumps(doc))
    return p


def _simple(cmd, jid, params, frame=3):
    return {"type": "SimpleItem", "command": cmd, "doJumpId": jid, "frame": frame,
            "autoContinue": True, "params": params}


def test_plan_items_complex_survey_do_jump_fence_rally(tmp_path):
    items = [_simple(22, 1, [0, 0, 0, None, 47.3977, 8.5456, 10]),
             {"type": "ComplexItem", "complexItemType": "survey",
              "TransectStyleComplexItem": {"Items": [
                  _simple(16, 2, [0, 0, 0, None, 47.3978, 8.5456, 10]),
                  _simple(206, 3, [10, 0, 1, 0, 0, 0, 0], frame=2)]}},
             _simple(177, 4, [2, 3, 0, 0, 0, 0, 0], frame=2),      # DO_JUMP to doJumpId 2
             _simple(20, 5, [0, 0, 0, 0, 0, 0, 0], frame=2)]
    fence = {"version": 2, "circles": [{"inclusion": True, "version": 1,
                                        "circle": {"center": [47.3977, 8.5456], "radius": 80}}],
             "polygons": [{"inclusion": False, "version": 1,
                           "polygon": [[47.398, 8.546], [47.398, 8.547], [47.399, 8.547]]}]}
    rally = {"version": 2, "points": [[47.3979, 8.5457, 15.0]]}
    p = load_plan(_plan(tmp_path, items, fence, rally))
    assert [i.command for i in p.mission] == [22, 16, 206, 177, 20]
    assert [i.seq for i in p.mission] == [0, 1, 2, 3, 4]
    assert p.mission[3].param1 == 1.0          # doJumpId 2 is seq 1
    assert math.isnan(p.mission[0].param4) and p.mission[0].x == 473977000
    assert [i.command for i in p.fence] == [5002, 5002, 5002, 5003]
    assert p.fence[0].param1 == 3 and p.fence[3].param1 == 80
    assert all(i.mission_type == 1 for i in p.fence)
    assert [(i.command, i.mission_type, i.z) for i in p.rally] == [(5100, 2, 15.0)]
    assert p.home == (47.397742, 8.545594, 488.0) and p.cruise_speed == 4


@pytest.mark.parametrize("bad, msg", [
    ([_simple(177, 1, [9, 1, 0, 0, 0, 0, 0], frame=2)], "doJumpId 9"),
    ([{"type": "SimpleItem", "command": 16, "params": [0, 0]}], "7 values"),
    ([_simple(16, 1, [0, 0, 0, "x", 47.0, 8.0, 10])], "params[3]"),
])
def test_bad_plans_name_the_item(tmp_path, bad, msg):
    with pytest.raises(PlanError) as e:
        load_plan(_plan(tmp_path, bad))
    assert msg in str(e.value) and "mission.items[0]" in str(e.value)


def test_not_a_plan(tmp_path):
    p = tmp_path / "x.plan"
    p.write_text("{}")
    with pytest.raises(PlanError, match="fileType"):
        load_plan(p)


def test_scenario_mission_plan_validated_before_running(tmp_path):
    plan = _plan(tmp_path, [_simple(22, 1, [0, 0, 0, None, 47.3977, 8.5456, 10])])
    sc = validate_scenario({"timeline": [{"mission": {"plan": plan.name}}],
                            "expect": {"photos": {"count": 3}}}, tmp_path / "s.yaml")
    st = sc.timeline[0]
    assert st.args["plan"] == str(plan) and len(st.args["items"].mission) == 1
    with pytest.raises(ScenarioError, match="timeline\\[0\\].mission.plan"):
        validate_scenario({"timeline": [{"mission": {"plan": "nope.plan"}}]}, tmp_path / "s.yaml")
    with pytest.raises(ScenarioError, match="expect.photos"):
        validate_scenario({"timeline": [{"arm": True}], "expect": {"photos": {}}},
                          tmp_path / "s.yaml")


def test_photos_expectation():
    line = [(i * 2.0, 10.0 * i, 0.0, 20.0, i) for i in range(5)]
    ok, worst, _, text = check_photos({"count": 5, "spacing": 10.0, "tol": 0.5, "max": 0.5},
                                      line)
    assert ok and worst == 0.0
    bent = line[:4] + [(8.0, 41.0, 0.0, 20.0, 4)]
    ok, worst, _, text = check_photos({"count": 5, "spacing": 10.0, "tol": 0.5, "max": 0.5},
                                      bent)
    assert not ok and abs(worst - 1.0) < 1e-9 and "off by" in text
    ok, *_ = check_photos({"count": 6, "spacing": None, "tol": 1.0, "max": 6}, line)
    assert not ok


def test_shipped_survey_plan_is_generated():
    r = subprocess.run([sys.executable, str(REPO / "tools" / "make_survey_plan.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
