"""Expectation judging, metrics, JUnit and campaign CSV handling on synthetic data
(no emulator: these are the pure functions the runner applies to a recorded flight)."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from sitl.scenario.expect import (RunRecord, Trace, compute_metrics, crash_check, evaluate,
                                  trace_from_truth_csv)
from sitl.scenario.schema import validate_scenario


def hover_trace(h=10.0, dip=0.0, t_fault=10.0, crash=False, yaw=0.0, n_end=0.0) -> Trace:
    """10 Hz: climb to h by t=5, hover; after t_fault a dip of `dip` m recovering in 3 s;
    land at t=25..30 (or fall at 12 m/s if crash)."""
    tr = Trace(source="synthetic")
    for k in range(0, 301):
        t = k / 10
        if t < 5:
            z = h * t / 5
        elif t < 25:
            z = h
            if t >= t_fault:
                z -= dip * max(0.0, 1 - (t - t_fault) / 3)
        else:
            z = max(0.0, h - (12.0 if crash else 2.0) * (t - 25))
        vd = 0.0
        if tr.t:
            vd = -(z + tr.d[-1]) / 0.1
        tr.t.append(t); tr.n.append(n_end * t / 30); tr.e.append(0.0); tr.d.append(-z)
        tr.vd.append(vd); tr.roll.append(math.radians(80) if crash and z == 0 else 0.01)
        tr.pitch.append(0.0); tr.yaw.append(yaw); tr.on_ground.append(z <= 0.05)
    return tr


def expect(d: dict) -> dict:
    return validate_scenario({"timeline": [{"arm": True}, {"label": "x", "after": 1}],
                              "expect": d}, "x.yaml").expect


def rec(**kw) -> RunRecord:
    r = RunRecord(name="x", route=[(0.0, 0.0)], end_t=30.0, labels={"x": 20.0})
    for k, v in kw.items():
        setattr(r, k, v)
    return r


def test_alt_error_and_recovery():
    tr = hover_trace(dip=1.2)
    r = rec(fault_t=10.0, altitude_end_t=25.0)
    m = compute_metrics(r, tr, 0.5)
    assert m.max_alt_err == __import__("pytest").approx(1.2, abs=0.05)
    assert 1.6 < m.t_recover < 2.0  # dip falls below 0.5 m after 3*(1-0.5/1.2) = 1.75 s
    assert not m.crashed
    ok, bad = evaluate(expect({"alt_error_after_fault": 1.5}), r, tr, m)[0], \
        evaluate(expect({"alt_error_after_fault": 1.0}), r, tr, m)[0]
    assert ok.ok and not bad.ok
    assert "1.20 m vs limit 1 m" in bad.text
    rw = evaluate(expect({"recovers_within": {"time": 1.0}}), r, tr, m)[0]
    assert not rw.ok and rw.measured > 1.0


def test_no_fault_means_fault_checks_fail():
    tr = hover_trace()
    c = evaluate(expect({"alt_error_after_fault": 1.0}), rec(), tr, compute_metrics(rec(), tr))[0]
    assert not c.ok and "no fault" in c.text


def test_crash_detected_from_trajectory():
    tr = hover_trace(crash=True)
    t, why, v = crash_check(tr)
    assert t is not None and v > 3.0
    m = compute_metrics(rec(fault_t=24.0), tr)
    checks = evaluate(expect({"no_crash": True, "crash": {"within": 5}}), rec(fault_t=24.0), tr, m)
    assert not checks[0].ok and "crashed" in checks[0].text
    assert checks[1].ok
    soft = hover_trace()
    assert crash_check(soft)[0] is None


def test_lands_within_heading_tilt():
    tr = hover_trace(yaw=math.radians(95), n_end=3.0)
    m = compute_metrics(rec(), tr)
    c = evaluate(expect({"lands_within": 2.0, "heading": {"target": 90, "tol": 3, "at": "x"},
                         "max_tilt": 1.0}), rec(), tr, m)
    assert not c[0].ok and c[0].measured == __import__("pytest").approx(3.0, abs=0.01)
    assert not c[1].ok and "off by 5.0 deg" in c[1].text
    assert c[2].ok


def test_mission_checks():
    tr = hover_trace()
    r = rec(waypoints=[(0.0, 0.0, 10.0), (0.0, 4.0, 10.0)], mission_start_t=5.0,
            mission_complete_t=20.0)
    c = evaluate(expect({"mission_complete_within": 10, "waypoints_reached": 2.0}), r, tr,
                 compute_metrics(r, tr))
    assert not c[0].ok and "15.0 s vs limit 10 s" in c[0].text
    assert not c[1].ok and c[1].measured == __import__("pytest").approx(4.0, abs=0.01)


def test_truth_csv_read_by_header(tmp_path):
    p = tmp_path / "sysid19.csv"
    p.write_text("extra,t_s,yaw,pitch,roll,d,e,n,vd,on_ground\n"
                 "x,0.0,0.1,0,0,-1.0,2.0,3.0,0.5,0\n"
                 "x,0.01,0.1,0,0,-1.0,2.0,3.0,0.5,0\n"
                 "x,0.02,0.1,0,")  # killed mid-line
    tr = trace_from_truth_csv(p)
    assert len(tr) == 2 and tr.n[0] == 3.0 and tr.e[0] == 2.0 and tr.yaw[1] == 0.1
    (tmp_path / "bad.csv").write_text("time,x\n1,2\n")
    assert trace_from_truth_csv(tmp_path / "bad.csv") is None


def test_junit_names_failed_expectation(tmp_path):
    from sitl.scenario.expect import Check
    from sitl.scenario.report import write_junit
    from sitl.scenario.runner import ScenarioResult
    good = ScenarioResult("a", "a.yaml", True, [Check("no_crash", True, 0.5, 3.0, "ok")])
    bad = ScenarioResult("b", "b.yaml", False, [Check("max_tilt", False, 12.5, 5.0,
                                                      "12.5 deg vs limit 5 deg")])
    write_junit([good, bad], tmp_path / "j.xml")
    s = ET.parse(tmp_path / "j.xml").getroot().find("testsuite")
    assert s.get("tests") == "2" and s.get("failures") == "1"
    f = [c for c in s.findall("testcase") if c.get("name") == "b"][0].find("failure")
    assert "max_tilt: 12.5 deg vs limit 5 deg" in f.get("message")


def test_campaign_csv_truncated_row_ignored(tmp_path):
    from sitl.scenario.campaign import FIELDS
    from sitl.scenario.report import read_rows
    p = tmp_path / "r.csv"
    full = ",".join("1" if f != "run_id" else "a" for f in FIELDS)
    p.write_text(",".join(FIELDS) + "\n" + full + "\n" + "b,1,0.5")
    assert [r["run_id"] for r in read_rows(p)] == ["a"]
