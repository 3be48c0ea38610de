"""`sitl campaign` with the local process executor: a 4-run sweep (2 motors x 2 lambdas)
produces its CSV and heatmaps; Ctrl-C leaves a valid CSV; --resume finishes what is missing
and never reruns a finished run. Instances 20-23."""
from __future__ import annotations

import csv
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
INSTANCES = "20-23"

BASE = """
name: mini
timeout: 40
telemetry_hz: 10
timeline:
  - arm: true
  - takeoff: 3
  - wait: {event: takeoff_complete, timeout: 20}
  - at: 12
expect:
  no_crash: true
  alt_error_after_fault: 1.0
"""
SPEC = """
name: mini
base: base.yaml
sweep:
  motors: [1, 2]
  lambda: [1.0, 0.8]
  onset: [7]
"""


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


STARTED: list[subprocess.Popen] = []


def campaign(tmp: Path, *extra: str) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-m", "sitl", "campaign", str(tmp / "spec.yaml"),
                          "--out", str(tmp / "out"), "--jobs", "2", "--instances", INSTANCES,
                          "--no-progress", *extra],
                         cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    STARTED.append(p)
    return p


@pytest.fixture(autouse=True)
def _stop_campaigns():
    """A failed test (e.g. a communicate() timeout) must not leave a campaign running: its
    workers would load the machine for every later test. Killing the parent is enough:
    workers and emulators get SIGTERM when it dies (PR_SET_PDEATHSIG)."""
    yield
    while STARTED:
        p = STARTED.pop()
        if p.poll() is None:
            p.kill()
            p.communicate(timeout=30)


@pytest.fixture(scope="module")
def camp(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("camp")
    (tmp / "base.yaml").write_text(textwrap.dedent(BASE))
    (tmp / "spec.yaml").write_text(textwrap.dedent(SPEC))
    return tmp


def test_interrupt_then_resume(camp):
    out = camp / "out"
    # 1) start, interrupt (SIGINT = Ctrl-C) once the first row is in: the CSV stays valid
    p = campaign(camp)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120 and p.poll() is None:
        f = out / "results.csv"
        if f.is_file() and len(f.read_text().splitlines()) >= 2:
            break
        time.sleep(0.1)
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    so, se = p.communicate(timeout=60)
    first = rows(out / "results.csv")
    assert 1 <= len(first) <= 4, so + se
    assert all(r["outcome"] in ("pass", "fail", "crash", "error") for r in first)
    # 2) resume: only the missing runs run
    p = campaign(camp, "--resume")
    so, se = p.communicate(timeout=240)
    assert p.returncode == 0, so + se
    assert f"{len(first)} already done, {4 - len(first)} to run" in so
    second = rows(out / "results.csv")
    assert sorted(r["run_id"] for r in second) == ["m1_l0.8_t7", "m1_l1_t7", "m2_l0.8_t7",
                                                   "m2_l1_t7"]
    assert second[:len(first)] == first  # finished rows untouched
    # 3) resume again: nothing to do, nothing rerun
    p = campaign(camp, "--resume")
    so, se = p.communicate(timeout=60)
    assert p.returncode == 0 and "4 already done, 0 to run" in so, so + se
    assert rows(out / "results.csv") == second
    # the summary printed is also saved beside results.csv, and the last line says where
    summary = (out / "summary.txt").read_text()
    assert summary.startswith("4 runs: ") and summary.strip() in so, summary
    assert f"summary: {out / 'summary.txt'}" in so.splitlines()[-1], so


def test_results_and_heatmaps(camp):
    out = camp / "out"
    rs = rows(out / "results.csv")
    assert len(rs) == 4
    for r in rs:
        assert r["outcome"] != "error", r["failures"]
        assert 20 <= int(r["instance"]) <= 23  # each run its own emulator from --instances
        float(r["max_alt_err"])  # a number for every run: the fault window was judged
        assert r["crashed"] in ("0", "1")
    by = {(r["motors"], r["lambda"]): r for r in rs}
    for m in ("1", "2"):
        healthy, weak = by[(m, "1")], by[(m, "0.8")]
        # lambda = 1 is the reference: level hover, no tilt; a 20 % weaker motor shows up
        # as an altitude dip and a tilt, measured over the same window
        assert float(healthy["max_alt_err"]) < 0.05, healthy
        assert float(weak["max_alt_err"]) > 2 * float(healthy["max_alt_err"]), (weak, healthy)
        assert float(weak["max_tilt"]) > float(healthy["max_tilt"]) + 1.0, (weak, healthy)
    pngs = list(out.glob("heatmap_*.png"))
    assert len(pngs) == 2 and all(p.stat().st_size > 5000 for p in pngs)
