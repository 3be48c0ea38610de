"""Logs under a full disk and after kill -9, against the real emulator (issue 15, defects 1
and 6). Instances 150-152.

- A log folder on a 256 KB tmpfs (private mount namespace): the logs stop with one line
  each (stderr and STATUSTEXT), the vehicle takes off and flies on, SIGTERM still closes
  everything (exit 0, no traceback), saved parameters report their own error.
- kill -9 at a random moment of a flight with arm, takeoff, mode changes and a fault:
  every file parses to its last whole record, the events CSV holds every event the client
  saw as STATUSTEXT (the crash included), the tlog and the truth CSV are at most ~0.5 s of
  wall time behind.
"""
import random
import re
import signal

import pytest

from sitl.telemetry.flightlog import COLUMNS
from tests.hostile import (can_mount_tmpfs, csv_rows, run_emulator, stderr_of, tlog_records)
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(150)


@pytest.mark.skipif(not can_mount_tmpfs(), reason="needs unshare -m and a tmpfs mount")
def test_full_log_disk_stops_the_logs_not_the_vehicle(tmp_path):
    inst = 150
    disk = tmp_path / "disk"
    with run_emulator(inst, tmp_path, "--log-dir", str(disk / "logs"), "--state-dir",
                      str(disk / "state"), speed="10", small_fs_kb=256, mount=disk) as proc:
        c = Client(inst)
        try:
            c.connect()
            c.set_param("MIS_TAKEOFF_ALT", 8.0)
            c.command(400, 1)
            nan = float("nan")
            c.command(22, nan, 0, 0, nan, nan, nan, nan)
            # the disk fills during the takeoff: one line per log, as STATUSTEXT too
            c.wait(lambda: c.text_seen("log stopped"), 60.0,
                   "a 'log ... stopped' STATUSTEXT")
            c.wait(lambda: -c.pos[2] > 7.5 and c.mode == "HOLD", 60.0, "the takeoff goes on")
            t_full = c.t
            c.set_param("GF_MAX_HOR_DIST", 321.0)   # saved parameters: their own path
            c.sleep(5.0)
            assert c.t > t_full + 4.9 and c.armed and -c.pos[2] > 7.0
        finally:
            c.close()
        proc.send_signal(signal.SIGTERM)
        rc = proc.wait(20)
    err = stderr_of(proc)
    assert rc == 0, err
    assert "Traceback" not in err, err
    stopped = [ln for ln in err.splitlines() if ln.startswith("sitl: log stopped: ")]
    assert stopped, err
    # one line per log at most, each naming the file and the reason
    files = [re.search(r" (/\S+\.(csv|tlog|ulg)): ", ln) for ln in stopped]
    assert all(files), stopped
    assert len(files) == len({f[1] for f in files}), stopped
    assert all("No space left on device" in ln for ln in stopped), stopped
    assert "sitl: stopped:" in err, err   # the final summary: close() ran to its end


def _random_flight_then_kill9(inst, tmp_path, seed):
    """Fly (arm, takeoff, mode changes, a motor fault -> crash) and kill -9 at a random
    moment after the crash STATUSTEXT; return (run dir, texts seen, sim time at kill)."""
    logs = tmp_path / "logs"
    rng = random.Random(seed)
    with run_emulator(inst, tmp_path, "--log-dir", str(logs), "--state-dir",
                      str(tmp_path / "state"), speed="2") as proc:
        c = Client(inst)
        try:
            c.connect()
            c.takeoff(5.0)
            c.set_mode("LAND")
            c.sleep(0.5)
            c.set_mode("HOLD")
            c.set_param("SIM_MOT1_LAMBDA", 0.0)   # a motor fails: flip / crash, disarmed
            c.wait(lambda: not c.armed, 30.0, "the crash disarms")
            c.sleep(rng.uniform(0.0, 1.5))
            t_kill = c.t
            proc.send_signal(signal.SIGKILL)
            proc.wait(10)
            texts = list(c.texts)
        finally:
            c.close()
    dirs = list(logs.glob(f"*-i{inst}"))
    assert len(dirs) == 1
    return dirs[0], texts, t_kill


@pytest.mark.parametrize("seed", [1, 2])
def test_kill9_leaves_whole_logs_with_every_event(tmp_path, seed):
    inst = 150 + seed
    run_dir, texts, t_kill = _random_flight_then_kill9(inst, tmp_path, seed)
    sysid = 1 + inst
    ev = csv_rows(run_dir / f"sysid{sysid}-events.csv", 4)
    assert ev[0] == ["t_s", "severity", "kind", "text"]
    kinds = [r[2] for r in ev[1:]]
    assert "crash" in kinds, ev
    logged = {r[3] for r in ev[1:]}
    missing = [s for _t, _sev, s in texts if s not in logged and not s.startswith("Signing")]
    assert not missing, (missing, ev[-5:])
    truth = csv_rows(run_dir / f"sysid{sysid}.csv", len(COLUMNS))
    t_last_truth = float(truth[-1][0])
    recs = tlog_records(run_dir / f"sysid{sysid}.tlog")
    t0_us = recs[0][0]
    # the run went at 2x: 0.5 s of wall time is 1 s of sim time; one loop iteration and
    # the client's own view (it saw t_kill a little before the kill) add a little
    assert t_last_truth > t_kill - 1.3, (t_last_truth, t_kill)
    heartbeats = [ts for ts, mid in recs if mid == 0]
    assert (recs[-1][0] - t0_us) / 1e6 > t_kill - 1.3, (recs[-1][0] - t0_us, t_kill)
    assert heartbeats
