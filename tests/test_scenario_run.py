"""`sitl test` end to end: the real emulator process driven over MAVLink by the runner.

Instances 18-19 (scenario area). One CLI call runs two scenarios of the same short flight:
one must pass, one has an impossible expectation (heading 180 deg where nothing ever yaws the
vehicle) and must fail naming it with the measured value and the limit.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
INSTANCES = "18"

SHORT = """
name: {name}
timeout: 60
timeline:
  - arm: true
  - takeoff: 3
  - wait: {{event: takeoff_complete, timeout: 20}}
  - after: 2
    label: hovering
    land: true
  - wait: {{event: landed, timeout: 30}}
expect:
  lands_within: 1.5
  no_crash: true
  heading: {{target: {heading}, tol: 10, at: hovering}}
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("scn")
    ok = tmp / "short.yaml"
    ok.write_text(textwrap.dedent(SHORT.format(name="short-hover", heading=0)))
    bad = tmp / "impossible.yaml"
    bad.write_text(textwrap.dedent(SHORT.format(name="impossible", heading=180)))
    refused = tmp / "refused.yaml"  # OFFBOARD without a setpoint stream: PX4 refuses it
    refused.write_text("name: refused\ntimeline:\n  - arm: true\n  - mode: OFFBOARD\n"
                       "expect: {no_crash: true}\n")
    junit = tmp / "junit.xml"
    rep = tmp / "report"
    r = subprocess.run([sys.executable, "-m", "sitl", "test", str(ok), str(bad), str(refused),
                        "--junit",
                        str(junit), "--speed", "max", "--report-dir", str(rep),
                        "--instance", INSTANCES],
                       cwd=REPO, capture_output=True, text=True, timeout=240)
    return r, junit, rep


def test_exit_code_and_lines(run):
    r, _, rep = run
    out = r.stdout
    assert r.returncode == 1, out + r.stderr  # one scenario fails
    assert "PASS short-hover" in out, out
    assert "FAIL impossible" in out, out
    # one line says where the report went
    assert out.splitlines()[-1].startswith(f"report: {rep}/ (a folder per scenario"), out
    # which expectation, measured value vs limit
    line = next(ln for ln in out.splitlines() if ln.startswith("FAIL impossible"))
    assert "heading:" in line, line  # names the failed expectation on the scenario's line
    assert "vs tolerance 10 deg" in line, line
    off_by = float(line.split("off by")[1].split("deg")[0])
    assert 170 <= off_by <= 180, line


def test_refused_command_is_reported(run):
    r, _, _ = run
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("FAIL refused"))
    assert "timeline: timeline[1] mode:" in line and "TEMPORARILY_REJECTED" in line, r.stdout


def test_junit(run):
    _, junit, _ = run
    root = ET.parse(junit).getroot()
    suite = root.find("testsuite")
    assert suite.get("tests") == "3" and suite.get("failures") == "2"
    cases = {c.get("name"): c for c in suite.findall("testcase")}
    assert cases["short-hover"].find("failure") is None
    fail = cases["impossible"].find("failure")
    assert fail is not None and "heading" in fail.get("message")
    props = {p.get("name"): float(p.get("value"))
             for p in cases["impossible"].iter("property")}
    assert props["heading.limit"] == pytest.approx(10)
    assert props["heading.measured"] > 170


def test_artifacts(run):
    _, _, rep = run
    for name in ("short-hover", "impossible"):
        d = rep / name
        assert (d / f"{name}.png").stat().st_size > 10000
        assert (d / "result.json").is_file()
        assert (d / "telemetry.csv").is_file()
        truth = list((d / "logs").glob("**/sysid*.csv"))
        assert truth, list(d.iterdir())
    import json
    res = json.loads((rep / "short-hover" / "result.json").read_text())
    assert res["passed"] and res["trace_source"].endswith(".csv")  # judged on ground truth
    lands = next(c for c in res["checks"] if c["name"] == "lands_within")
    assert lands["measured"] < 1.5


def _children(pid: int) -> list[int]:
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_killed_runner_leaves_no_emulator(tmp_path):
    """`sitl test` killed with SIGKILL (a CI timeout) takes its emulator with it."""
    sc = tmp_path / "long.yaml"
    sc.write_text("name: long\ntimeout: 600\ntimeline:\n  - wait: {event: armed, timeout: 600}\n"
                  "expect: {no_crash: true}\n")
    p = subprocess.Popen([sys.executable, "-m", "sitl", "test", str(sc), "--speed", "1",
                          "--instance", "39", "--no-plot",
                          "--report-dir", str(tmp_path / "rep")],
                         cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kids: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while not kids and time.monotonic() < deadline and p.poll() is None:
            kids = _children(p.pid)
            time.sleep(0.05)
        assert kids, "the runner started no emulator"
        p.kill()
        p.wait(10)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(Path(f"/proc/{k}").exists() for k in kids):
            time.sleep(0.05)
        alive = [k for k in kids if Path(f"/proc/{k}").exists()
                 and Path(f"/proc/{k}/stat").read_text().split()[2] != "Z"]
        assert not alive, f"emulator(s) {alive} outlived the killed runner"
    finally:
        if p.poll() is None:
            p.kill()
        for k in kids:
            try:
                os.kill(k, signal.SIGKILL)
            except OSError:
                pass
