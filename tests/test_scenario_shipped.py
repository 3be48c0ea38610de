"""The shipped scenarios keep saying what configs/scenarios/README.md says they show:
all pass against the current emulator (the motor-loss one by crashing, as expected).
One `sitl test` call, instance 19."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
SHIPPED = sorted((REPO / "configs" / "scenarios").glob("*.yaml"))


def test_shipped_scenarios_pass(tmp_path):
    r = subprocess.run([sys.executable, "-m", "sitl", "test", *map(str, SHIPPED), "--speed", "max",
                        "--report-dir", str(tmp_path), "--instance", "19", "--no-plot"],
                       cwd=REPO, capture_output=True, text=True, timeout=420)
    assert r.returncode == 0, r.stdout + r.stderr
    names = [yaml.safe_load(p.read_text())["name"] for p in SHIPPED]
    for n in names:
        assert f"PASS {n}" in r.stdout, r.stdout
    loss = json.loads((tmp_path / "motor-loss-20m" / "result.json").read_text())
    assert loss["metrics"]["crashed"] and loss["metrics"]["touchdown_speed"] > 5.0
    # the gentle landings read the model's touchdown speed (a hop right after the contact
    # made these read 0.0 m/s: issue 16)
    for name in ("motor-loss-20m-ftc", "motor-loss-20m-ftc-detect", "takeoff-hover-land"):
        res = json.loads((tmp_path / name / "result.json").read_text())
        assert 0.5 < res["metrics"]["touchdown_speed"] < 1.0, (name, res["metrics"])
