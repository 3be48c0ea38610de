"""A short soak (5 min of sim time at --speed max, fuzzed traffic beside the missions):
no exceptions, no heartbeat gaps, bounded memory; with the attacks of issue 15: signing on
with an unsigned fuzzer sweeping fresh ports, then kill -9 cycles (zero lost events, whole
files) and a flood that reaches the log cap. Instances 36 and 37."""
import json
import subprocess
import sys

import pytest

from tests.emulator import REPO

pytestmark = pytest.mark.timeout(600)


def test_short_soak(tmp_path):
    out = tmp_path / "soak.json"
    r = subprocess.run([sys.executable, "tools/soak.py", "--duration", "300", "--instance", "36",
                        "--json", str(out)], cwd=REPO, capture_output=True, text=True,
                       timeout=560)
    assert out.exists(), r.stdout + r.stderr
    rep = json.loads(out.read_text())
    assert rep["exceptions"] == 0, rep
    assert rep["client_socket_drops"] <= 0, rep  # else the gap count below is not the vehicle's
    assert rep["heartbeat_gaps"] == 0, rep
    assert rep["emulator_alive_at_end"], rep
    assert rep["missions_completed"] >= 1 and rep["missions_failed"] == 0, rep
    assert rep["rss_growth_mb"] < 5.0, rep
    assert rep["fuzz_datagrams"] > 100, rep
    assert rep["sim_s"] >= 300, rep
    assert rep["signed"] and rep["refused_summary_lines"] >= 1, rep   # unsigned sweeps refused
    assert rep["kill9_cycles"] == 3 and rep["kill9_lost_events"] == 0, rep
    assert rep["kill9_broken_files"] == 0 and rep["kill9_restart_failures"] == 0, rep
    assert rep["diskcap_cap_lines"] == 1 and rep["diskcap_answers_after"], rep
    assert not rep["diskcap_armed_by_flood"] and rep["diskcap_refused_logged"] == 0, rep
    assert r.returncode == 0, r.stdout + r.stderr
