"""A short soak (5 min of sim time at --speed max, fuzzed traffic beside the missions):
no exceptions, no heartbeat gaps, bounded memory. Instance 36."""
import json
import subprocess
import sys

import pytest

from tests.emulator import REPO

pytestmark = pytest.mark.timeout(400)


def test_short_soak(tmp_path):
    out = tmp_path / "soak.json"
    r = subprocess.run([sys.executable, "tools/soak.py", "--duration", "300", "--instance", "36",
                        "--json", str(out)], cwd=REPO, capture_output=True, text=True,
                       timeout=380)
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
    assert r.returncode == 0, r.stdout + r.stderr
