"""The same `sitl campaign` run twice (lockstep, the default; two runs in parallel) gives
byte-identical truth and event CSVs, the same results row for every run, and every fault at
its onset exactly (issue 17). Instances 94-97."""
from __future__ import annotations

import csv
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
INSTANCES = "94-97"

BASE = """
name: mini-inproc
timeout: 40
telemetry_hz: 10
timeline:
  - arm: true
  - takeoff: 3
  - wait: {event: takeoff_complete, timeout: 20}
  - after: 0.5
    goto: {n: 1, e: 1, alt: 4}
  - at: 10
schedule:
  - on: {altitude_above: 3.5}
    param: {MPC_XY_VEL_MAX: 3.0}
expect:
  no_crash: true
  alt_error_after_fault: 1.5
"""
SPEC = """
name: mini-inproc
base: base.yaml
sweep:
  motors: [1, 3]
  lambda: [0.7]
  onset: [6]
"""
# columns that depend on the machine, not on the flight
WALL = {"wall_time", "startup_time", "emulator_cpu", "client_cpu", "instance", "worker"}


def campaign(tmp: Path, out: str, *extra: str) -> Path:
    p = subprocess.run([sys.executable, "-m", "sitl", "campaign", str(tmp / "spec.yaml"),
                        "--out", str(tmp / out), "--jobs", "2", "--instances", INSTANCES,
                        "--no-progress", "--keep-runs", *extra],
                       cwd=REPO, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    return tmp / out


def logs(out: Path) -> dict[str, tuple[bytes, bytes]]:
    """run id -> (truth CSV, events CSV) bytes."""
    got = {}
    for run in sorted((out / "runs").iterdir()):
        truth = next(p for p in run.glob("logs/*/sysid*.csv") if not p.name.endswith("-events.csv"))
        got[run.name] = (truth.read_bytes(), truth.with_name(truth.stem + "-events.csv").read_bytes())
    return got


def results(out: Path) -> dict[str, dict]:
    with open(out / "results.csv", newline="") as f:
        return {r["run_id"]: {k: v for k, v in r.items() if k not in WALL}
                for r in csv.DictReader(f)}


@pytest.fixture(scope="module")
def outs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("replay")
    (tmp / "base.yaml").write_text(textwrap.dedent(BASE))
    (tmp / "spec.yaml").write_text(textwrap.dedent(SPEC))
    return {"a": campaign(tmp, "a"), "b": campaign(tmp, "b")}


@pytest.mark.slow
def test_the_same_campaign_twice_is_byte_identical(outs):
    a, b = logs(outs["a"]), logs(outs["b"])
    assert sorted(a) == ["m1_l0.7_t6", "m3_l0.7_t6"]
    for rid in a:
        assert len(a[rid][0]) > 20_000          # a real flight's log
        assert a[rid] == b[rid], rid
    assert results(outs["a"]) == results(outs["b"])


@pytest.mark.slow
def test_every_fault_is_at_its_onset_exactly(outs):
    ra = results(outs["a"])
    assert all(r["outcome"] in ("pass", "fail") and r["fault_t"] == "6" for r in ra.values()), ra


@pytest.mark.slow
def test_the_worker_records_the_emulator_cpu(outs):
    with open(outs["a"] / "results.csv", newline="") as f:
        for r in csv.DictReader(f):
            assert 0.0 < float(r["emulator_cpu"]) < float(r["wall_time"]) + 1.0
            assert float(r["client_cpu"]) >= 0.0
