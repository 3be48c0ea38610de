"""Scenario and campaign file validation (no emulator, no sockets)."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sitl.scenario.schema import ScenarioError, load_scenario

REPO = Path(__file__).resolve().parent.parent
SHIPPED = sorted((REPO / "configs" / "scenarios").glob("*.yaml"))

GOOD = """
name: t
timeline:
  - arm: true
  - takeoff: 5
  - wait: {event: takeoff_complete, timeout: 20}
  - mission: {waypoints: [[10, 0, 5], {n: 10, e: 10, alt: 5}], speed: 3}
  - start_mission: true
  - after: 2
    lambda: {1: 0.7}
  - on: {mission_item_reached: 1}
    label: wp1
    fail_motor: [2, 3]
  - fail_motor: {motors: 1, duration: 0.15}
  - wait: [landed, crash]
schedule:
  - at: 30
    param: {SIM_MOT4_LAMBDA: 0.9}
expect:
  mission_complete_within: 60
  waypoints_reached: 2
  heading: {target: 90, tol: 5, at: wp1}
  alt_error_after_fault: {max: 1.5, settle: 2}
  no_crash: true
"""


def write(tmp_path, text, name="s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_good_scenario_parses(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD))
    assert sc.name == "t"
    assert [s.action for s in sc.timeline] == ["arm", "takeoff", "wait", "mission",
                                               "start_mission", "lambda", "fail_motor", "fail_motor",
                                               "wait"]
    assert sc.timeline[1].args == {"alt": 5.0}
    assert sc.timeline[2].timeout == 20.0
    assert sc.timeline[3].args["waypoints"][1].e == 10.0
    assert sc.timeline[5].after == 2.0 and sc.timeline[5].args["values"] == {1: 0.7}
    assert sc.timeline[6].args["motors"] == (2, 3) and sc.timeline[6].label == "wp1"
    assert sc.timeline[6].args["duration"] == 0.0
    assert sc.timeline[7].args == {"motors": (1,), "duration": 0.15}
    assert [n for n, _ in sc.timeline[8].args["event"].names] == ["landed", "crash"]
    assert sc.schedule[0].at == 30.0
    assert sc.expect["alt_error_after_fault"] == {"max": 1.5, "settle": 2.0, "window": None}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_scenarios_are_valid(path):
    assert load_scenario(path).timeline


def test_at_least_six_shipped():
    assert len(SHIPPED) >= 6


BAD = [
    # (yaml, key in the message, words of the reason)
    ("timeline: []", "timeline", "non-empty"),
    ("name: x", "timeline", "required"),
    ("timeline: [{takeoff: -3}]", "timeline[0].takeoff.alt", "must be >"),
    ("timeline: [{fly: 1}]", "timeline[0].fly", "unknown key"),
    ("timeline: [{arm: true, land: true}]", "timeline[0]", "one action per step"),
    ("timeline: [{wait: teleported}]", "timeline[0].wait", "unknown event"),
    ("timeline: [{lambda: {5: 0.5}}]", "timeline[0].lambda.5", "1..4"),
    ("timeline: [{fail_motor: {motors: 2, duration: -1}}]", "timeline[0].fail_motor.duration",
     ">= 0"),
    ("timeline: [{fail_motor: {duration: 1}}]", "timeline[0].fail_motor.motors", "required"),
    ("timeline: [{lambda: {1: 1.5}}]", "timeline[0].lambda.1", "<= 1"),
    ("timeline: [{param: {NOT_A_PARAM: 1}}]", "timeline[0].param.NOT_A_PARAM", "unknown"),
    ("timeline: [{mission: {waypoints: [[1, 2]]}}]", "timeline[0].mission.waypoints[0]", "expected"),
    ("timeline: [{goto: {n: 1, e: 2}}]", "timeline[0].goto.alt", "required"),
    ("timeline: [{mode: WARP}]", "timeline[0].mode", "unknown mode"),
    ("timeline: [{land: true}]\nexpect: {lands_within: -1}", "expect.lands_within", "must be >"),
    ("timeline: [{land: true}]\nexpect: {fly_well: true}", "expect.fly_well", "unknown key"),
    ("timeline: [{land: true}]\nexpect: {heading: {target: 0, tol: 5, at: nowhere}}",
     "expect.heading.at", "not a timeline label"),
    ("timeline: [{land: true}]\nvehicle: {vehicle: {mass: -1}}", "vehicle.vehicle.mass", "below"),
    ("timeline: [{land: true}]\nvehicle: {warp: {x: 1}}", "vehicle.warp", "unknown section"),
    ("timeline: [{land: true}]\nschedule: [{lambda: {1: 0.5}}]", "schedule[0]", "needs `at` or `on`"),
    ("timeline: [{at: 1, after: 2}]", "timeline[0]", "not both"),
    ("timeline: [{land: true}", "line", "invalid YAML"),
]


@pytest.mark.parametrize("text,key,reason", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_scenarios_name_file_key_reason(tmp_path, text, key, reason):
    p = write(tmp_path, text)
    with pytest.raises(ScenarioError) as ei:
        load_scenario(p)
    msg = str(ei.value)
    assert msg.startswith(str(p)), msg
    assert key in msg and reason in msg, msg


def test_cli_rejects_malformed_before_starting(tmp_path):
    """`sitl test` exits 2 with file/key/reason and starts no emulator (no instance used)."""
    good = write(tmp_path, "timeline: [{arm: true}]", "good.yaml")
    bad = write(tmp_path, "timeline: [{takeoff: {alt: fast}}]", "bad.yaml")
    r = subprocess.run([sys.executable, "-m", "sitl.scenario.cli", "test", str(good), str(bad),
                        "--report-dir", str(tmp_path / "rep")],
                       cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert f"{bad}: timeline[0].takeoff.alt: expected a number" in r.stderr
    assert not (tmp_path / "rep").exists()  # nothing ran, not even the good one


def test_campaign_spec_validation(tmp_path):
    from sitl.scenario.campaign import load_campaign
    base = write(tmp_path, "timeline: [{arm: true}]", "base.yaml")
    spec = write(tmp_path, f"""
        base: {base.name}
        sweep: {{motors: [1, [2, 3]], lambda: [1.0, 0.5], onset: [3]}}
        """, "c.yaml")
    c = load_campaign(spec)
    runs = c.runs()
    assert [r["run_id"] for r in runs] == ["m1_l1_t3", "m1_l0.5_t3", "m2+3_l1_t3", "m2+3_l0.5_t3"]
    bad = write(tmp_path, f"base: {base.name}\nsweep: {{lambda: [2], onset: [3]}}", "b.yaml")
    with pytest.raises(ScenarioError, match=r"b\.yaml: sweep\.lambda\[0\]: 2 must be <= 1"):
        load_campaign(bad)
    bad2 = write(tmp_path, "base: nope.yaml\nsweep: {lambda: [1], onset: [3]}", "b2.yaml")
    with pytest.raises(ScenarioError, match=r"b2\.yaml: base: file not found"):
        load_campaign(bad2)
    bad3 = write(tmp_path, f"base: {base.name}\nsweep: {{lambda: [1], onset: [3], "
                           f"params: {{NOPE: [1]}}}}", "b3.yaml")
    with pytest.raises(ScenarioError, match=r"sweep\.params\.NOPE: unknown MAVLink parameter"):
        load_campaign(bad3)


def test_transient_faults_in_scenarios_and_campaigns(tmp_path):
    """`lambda: {m: x, duration: s}` and the campaign's `duration` axis: transient faults the
    vehicle ends itself (INJECT_FAILURE WRONG, param4 = lambda, param5 = duration)."""
    from sitl.scenario.campaign import build_scenario, load_campaign
    sc = load_scenario(write(tmp_path, "timeline: [{lambda: {2: 0.3, duration: 0.2}}]"))
    assert sc.timeline[0].args == {"values": {2: 0.3}, "duration": 0.2}
    assert load_scenario(write(tmp_path, "timeline: [{lambda: {2: 0.3}}]", "p.yaml")
                         ).timeline[0].args == {"values": {2: 0.3}, "duration": 0.0}
    with pytest.raises(ScenarioError, match=r"timeline\[0\]\.lambda: expected at least one"):
        load_scenario(write(tmp_path, "timeline: [{lambda: {duration: 1}}]", "q.yaml"))
    base = write(tmp_path, "timeline: [{arm: true}]", "base.yaml")
    spec = write(tmp_path, f"""
        base: {base.name}
        sweep: {{motors: [1], lambda: [0.0], onset: [3], duration: [0.1, 0.5]}}
        heatmaps: [{{x: duration, y: lambda, value: max_alt_err}}]
        """, "c.yaml")
    runs = load_campaign(spec).runs()
    assert [r["run_id"] for r in runs] == ["m1_l0_t3_d0.1", "m1_l0_t3_d0.5"]
    step = build_scenario(runs[1]).schedule[-1]
    assert step.at == 3.0 and step.args == {"values": {1: 0.0}, "duration": 0.5}
    bad = write(tmp_path, f"base: {base.name}\nsweep: {{lambda: [1], onset: [3]}}\n"
                          "heatmaps: [{x: duration, y: lambda, value: max_alt_err}]", "b.yaml")
    with pytest.raises(ScenarioError, match=r"heatmaps\[0\]\.x: 'duration' is not a sweep axis"):
        load_campaign(bad)


def _campaign_specs() -> list[Path]:
    import yaml
    return [p for p in sorted((REPO / "configs" / "campaigns").glob("*.yaml"))
            if "sweep" in (yaml.safe_load(p.read_text()) or {})]   # not the base scenarios


def test_campaigns_are_shipped():
    assert len(_campaign_specs()) >= 4


@pytest.mark.parametrize("path", _campaign_specs(), ids=lambda p: p.name)
def test_shipped_campaigns_are_valid(path):
    from sitl.scenario.campaign import load_campaign
    assert load_campaign(path).runs()
