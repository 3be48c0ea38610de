"""tools/bench_model.py prints its lines in the documented format. The performance targets
themselves (full >= 60k steps/s, batch >= 1M vehicle-steps/s) are machine figures, checked
by running the tool; here only a floor far below them guards against a gross regression
(e.g. numpy creeping into the single-vehicle hot path)."""
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_bench_output_format():
    out = subprocess.run([sys.executable, "tools/bench_model.py", "--seconds", "0.3",
                          "--only", "full,simplified,batch1000"], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    pats = [r"full: (\d+) steps/s", r"simplified: (\d+) steps/s",
            r"batch1000: (\d+) vehicle-steps/s"]
    assert len(lines) == 3
    rates = []
    for line, pat in zip(lines, pats):
        m = re.fullmatch(pat, line)
        assert m, line
        rates.append(int(m.group(1)))
    assert rates[0] > 10_000 and rates[1] > 5_000 and rates[2] > 100_000
