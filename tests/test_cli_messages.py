"""What a new user sees when something is in the way: a second emulator on a busy instance,
a campaign rerun into a folder with results, a missing optional extra (tqdm, matplotlib,
dask). Each is one line naming the way out, never a traceback. Instances 70-74.

The test venv has every extra installed, so a missing one is simulated: a sitecustomize
on PYTHONPATH puts ``sys.modules[name] = None`` for the modules in $SITL_TEST_HIDE, which
makes ``import name`` fail as if the package were not installed (the emulators a run
starts inherit it, and need none of them)."""
from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sitl.cli import main
from tests.emulator import REPO, emulator, output

pytestmark = pytest.mark.timeout(180)

SHIM = """
import os, sys
for _name in os.environ.get("SITL_TEST_HIDE", "").split(","):
    if _name:
        sys.modules[_name] = None
"""
BASE = """
name: mini
timeout: 30
telemetry_hz: 10
timeline:
  - arm: true
  - takeoff: 3
  - wait: {event: takeoff_complete, timeout: 20}
  - at: 9
expect:
  no_crash: true
"""
SPEC = """
name: mini
base: base.yaml
sweep:
  motors: [1, 2]
  lambda: [1.0]
  onset: [7]
heatmaps: [{x: lambda, y: motors, value: max_alt_err}]
"""


def without(tmp: Path, *modules: str) -> dict:
    """Environment of a child process in which ``modules`` cannot be imported."""
    shim = tmp / "shim"
    shim.mkdir(exist_ok=True)
    (shim / "sitecustomize.py").write_text(SHIM)
    path = os.pathsep.join(p for p in (str(shim), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path, "SITL_TEST_HIDE": ",".join(modules)}


def sitl(args: list[str], env: dict | None = None, timeout: float = 120):
    return subprocess.run([sys.executable, "-m", "sitl", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def camp(tmp_path):
    (tmp_path / "base.yaml").write_text(textwrap.dedent(BASE))
    (tmp_path / "spec.yaml").write_text(textwrap.dedent(SPEC))
    return tmp_path


def test_the_shim_hides_a_module(tmp_path):
    p = subprocess.run([sys.executable, "-c", "import tqdm"], env=without(tmp_path, "tqdm"),
                       capture_output=True, text=True, timeout=30)
    assert p.returncode != 0 and "import of tqdm halted" in p.stderr


def test_second_emulator_on_the_same_instance(tmp_path):
    with emulator(73, "--no-log", zenoh=True) as first:
        deadline = time.monotonic() + 30  # until the first one has opened all its ports
        while "Ctrl-C to stop" not in output(first):
            assert first.poll() is None and time.monotonic() < deadline, output(first)
            time.sleep(0.05)
        state = ["--state-dir", str(tmp_path / "state"), "--no-log", "--duration", "1"]
        z = sitl(["run", "--instance", "73", *state], timeout=60)
        m = sitl(["run", "--instance", "73", "--no-zenoh", *state], timeout=60)
    for p, port in ((z, "7520"), (m, "18643")):
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 1 and len(lines) == 1, p.stderr
        assert port in lines[0] and "in use" in lines[0], lines[0]
        assert re.search(r"use --instance (\d+)", lines[0]), lines[0]
        assert int(re.search(r"use --instance (\d+)", lines[0]).group(1)) > 73
    assert "--no-zenoh" in z.stderr and ".rs:" not in z.stderr and "/root/" not in z.stderr


def test_campaign_rerun_does_not_overwrite_results(camp, capsys):
    out = camp / "out"
    out.mkdir()
    (out / "results.csv").write_text("run_id,outcome\nold,pass\n")
    spec = str(camp / "spec.yaml")
    assert main(["campaign", spec, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--resume" in err and "--force" in err, err
    assert main(["campaign", spec, "--out", str(out), "--resume", "--force"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--resume" in err and "--force" in err, err
    assert (out / "results.csv").read_text() == "run_id,outcome\nold,pass\n"


def test_campaign_without_tqdm_and_matplotlib_runs_with_notes(camp):
    out = camp / "out"
    (out).mkdir()
    (out / "results.csv").write_text("run_id,outcome\nold,pass\n")  # replaced: --force
    p = sitl(["campaign", str(camp / "spec.yaml"), "--out", str(out), "--jobs", "1",
              "--limit", "1", "--instances", "70-71", "--force"],
             env=without(camp, "tqdm", "matplotlib"))
    assert p.returncode == 0, p.stdout + p.stderr
    assert "Traceback" not in p.stderr, p.stderr
    notes = [ln for ln in p.stderr.splitlines() if "note:" in ln]
    assert len(notes) == 2, p.stderr
    assert "progress bar" in notes[0] and "pip install -e '.[campaign]'" in notes[0]
    assert "heat maps" in notes[1] and "pip install -e '.[plot]'" in notes[1]
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and rows[0]["outcome"] == "pass", rows
    assert not list(out.glob("heatmap_*"))


def test_campaign_cluster_without_dask_refused_before_any_work(camp):
    out = camp / "out"
    p = sitl(["campaign", str(camp / "spec.yaml"), "--out", str(out), "--cluster",
              "tcp://127.0.0.1:9"], env=without(camp, "distributed"), timeout=60)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "--cluster" in lines[0] and "pip install -e '.[campaign]'" in lines[0]
    assert not out.exists()


def test_sitl_test_without_matplotlib_says_there_is_no_plot(camp):
    rep = camp / "report"
    p = sitl(["test", str(camp / "base.yaml"), "--instance", "72", "--report-dir", str(rep)],
             env=without(camp, "matplotlib"))
    assert p.returncode == 0, p.stdout + p.stderr
    assert "Traceback" not in p.stderr, p.stderr
    notes = [ln for ln in p.stderr.splitlines() if "note:" in ln]
    assert len(notes) == 1 and "pip install -e '.[plot]'" in notes[0], p.stderr
    assert (rep / "mini" / "result.json").is_file()
    assert not (rep / "mini" / "plot-error.txt").exists()
    assert not list((rep / "mini").glob("*.png"))


def test_output_folder_that_is_a_file_names_the_option(camp, capsys):
    f = camp / "afile"
    f.write_text("x")
    for argv, option in ((["campaign", str(camp / "spec.yaml"), "--out", str(f)], "--out"),
                         (["test", str(camp / "base.yaml"), "--report-dir", str(f)],
                          "--report-dir")):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and f"error: {option} {f}: not a folder" in err, err
