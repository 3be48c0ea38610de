"""The distributed executor: a small campaign spread over a local Dask cluster (a real
scheduler and two worker processes on 127.0.0.1), started here as CI would. Instances 24-27."""
from __future__ import annotations

import csv
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import distributed  # the optional extra sitl[campaign]; part of the test extra, so CI has it

REPO = Path(__file__).resolve().parent.parent

BASE = """
name: mini-dask
timeout: 40
telemetry_hz: 10
timeline:
  - arm: true
  - takeoff: 3
  - wait: {event: takeoff_complete, timeout: 20}
  - at: 10
expect:
  no_crash: true
"""
SPEC = """
name: mini-dask
base: base.yaml
sweep: {motors: [3], lambda: [1.0, 0.7], onset: [6]}
"""


def test_campaign_on_local_dask_cluster(tmp_path):
    (tmp_path / "base.yaml").write_text(textwrap.dedent(BASE))
    (tmp_path / "spec.yaml").write_text(textwrap.dedent(SPEC))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        r = subprocess.run([sys.executable, "-m", "sitl", "campaign", str(tmp_path / "spec.yaml"),
                            "--out", str(tmp_path / "out"), "--cluster", cluster.scheduler_address,
                            "--instances", "24-27", "--no-progress"],
                           cwd=REPO, capture_output=True, text=True, timeout=240)
        assert r.returncode == 0, r.stdout + r.stderr
        assert "dask cluster tcp://127.0.0.1" in r.stdout and "(2 workers)" in r.stdout
        with distributed.Client(cluster) as c:
            worker_pids = {str(pid) for pid in c.run(os.getpid).values()}
    with open(tmp_path / "out" / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["run_id"] for r in rows) == ["m3_l0.7_t6", "m3_l1_t6"]
    assert all(r["outcome"] in ("pass", "fail", "crash") for r in rows), rows
    assert {r["instance"] for r in rows} <= {"24", "25", "26", "27"}
    # the runs executed in the cluster's worker processes, not in the CLI process
    assert {r["worker"].split(":")[1] for r in rows} <= worker_pids, (rows, worker_pids)
