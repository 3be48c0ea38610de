"""The shipped integrator is accurate enough (issue 17's bound): tools/physics_rate_study.py
flies the first 20 s of the square mission (take-off, the first leg) with RK4 and with the
midpoint rule at the default 500 Hz, and both stay within 1 mm and 0.1 deg of the same
flight integrated by RK4 at 10 kHz (docs/integrator.md has the full 60 s figures)."""
import json
import subprocess
import sys
from pathlib import Path

from sitl.config import load_config

REPO = Path(__file__).resolve().parent.parent


def test_the_default_integrator_flies_the_square_within_the_bound(tmp_path):
    cfg = load_config()
    out = tmp_path / "study.json"
    run = subprocess.run([sys.executable, "tools/physics_rate_study.py", "--seconds", "20",
                          "--rates", str(cfg["physics.rate_hz"]), "--integrator", "rk4,rk2",
                          "--json", str(out)], cwd=REPO, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    rows = {r["integrator"]: r for r in json.loads(out.read_text())}
    assert set(rows) == {"rk4", "rk2"} and cfg["physics.integrator"] in rows
    for r in rows.values():
        assert r["farthest_north_m"] > 10.0, r          # it flew the first leg
        assert r["max_pos_diff_m"] < 1e-3 and r["max_att_diff_deg"] < 0.1, r
    # the candidates really are the two methods: the midpoint rule is the less exact one
    assert rows["rk2"]["max_att_diff_deg"] > 10 * rows["rk4"]["max_att_diff_deg"], rows
