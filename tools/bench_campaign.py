#!/usr/bin/env python3
"""Campaign throughput benchmark: runs/minute for 30 s (sim) scenarios, and where a run's
wall time goes (interpreter start, imports, emulator start to first heartbeat, flying).

    python tools/bench_campaign.py [--runs 20] [--jobs 2] [--spec configs/campaigns/pair_sweep.yaml]

Prints one line per measurement; the runs/min figure is (finished runs) / (wall time of the
whole campaign, process pool start included) * 60. Because the machine may be shared, it
also prints the CPU time per run (getrusage of the campaign process tree) and the rate
that CPU cost allows on idle cores.
"""
from __future__ import annotations

import argparse
import csv
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Every emulator this tool starts (and any App it builds) keeps its parameters, signing
# stamps and lock files in a temporary state dir, never in the user's ~/.local/state/sitl.
if not os.environ.get("SITL_STATE_DIR", "").startswith(tempfile.gettempdir()):
    os.environ["SITL_STATE_DIR"] = tempfile.mkdtemp(prefix="sitl-tool-state-")

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))


def wall(cmd: list[str], n: int = 3) -> float:
    """Median wall time [s] of a command."""
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=REPO, capture_output=True, check=False)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def import_profile() -> list[tuple[float, str]]:
    """Top cumulative import times [s] of the emulator process (python -X importtime)."""
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "sitl", "run", "--instance",
                        "27", "--speed", "max", "--no-zenoh", "--no-log", "--duration", "0.001"],
                       cwd=REPO, capture_output=True, text=True)
    out = []
    for line in r.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|(\s*)(\S+)", line)
        if m and len(m.group(3)) <= 1:  # top-level imports only
            out.append((int(m.group(2)) / 1e6, m.group(4)))
    return sorted(out, reverse=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=32)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--spec", default=str(REPO / "configs/campaigns/pair_sweep.yaml"))
    ap.add_argument("--skip-startup", action="store_true")
    ap.add_argument("--launcher", choices=("fork", "spawn"), default="fork")
    a = ap.parse_args()
    py = sys.executable
    if not a.skip_startup:
        print(f"python -c pass:                 {wall([py, '-c', 'pass']):.3f} s")
        print(f"python -m sitl --help:          {wall([py, '-m', 'sitl', '--help']):.3f} s")
        print(f"python -m sitl run --duration 0.001 (start + stop): "
              f"{wall([py, '-m', 'sitl', 'run', '--instance', '27', '--speed', 'max', '--no-zenoh', '--no-log', '--duration', '0.001']):.3f} s")
        prof = import_profile()
        print(f"imports of `sitl run` (top level, cumulative): {sum(t for t, _ in prof):.3f} s, "
              "largest:")
        for t, name in prof[:8]:
            print(f"  {t:6.3f} s  {name}")
    from sitl.scenario.campaign import load_campaign
    spec = load_campaign(a.spec)
    n = min(a.runs, len(spec.runs()))
    with tempfile.TemporaryDirectory(prefix="bench-camp-") as tmp:
        # a spec with only the first n runs: cut the lambda axis / motors as needed
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        r = subprocess.run([py, "-m", "sitl", "campaign", a.spec, "--out", tmp, "--jobs",
                            str(a.jobs), "--no-progress", "--limit", str(n),
                            "--launcher", a.launcher],
                           cwd=REPO, capture_output=True, text=True)
        dt = time.perf_counter() - t0
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
        if r.returncode != 0:
            print(r.stdout, r.stderr)
            return 1
        with open(Path(tmp) / "results.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    sims = [float(x["sim_time"]) for x in rows if x["sim_time"]]
    walls = [float(x["wall_time"]) for x in rows if x["wall_time"]]
    starts = [float(x["startup_time"]) for x in rows if x["startup_time"]]
    outcomes = {o: sum(x["outcome"] == o for x in rows) for o in ("pass", "fail", "crash", "error")}
    print(f"campaign: {len(rows)} runs, jobs {a.jobs}, launcher {a.launcher}, "
          f"{dt:.1f} s wall (CLI start included)")
    print(f"  throughput:          {60 * len(rows) / dt:.1f} runs/min (measured, wall clock; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    cores = os.cpu_count() or 1
    print(f"  CPU per run:         {cpu / len(rows):.2f} s (CLI + workers + emulators, user+sys)")
    print(f"  CPU-bound capacity:  {60 * cores / (cpu / len(rows)):.1f} runs/min on {cores} idle "
          f"cores (= 60 * cores / CPU per run)")
    print(f"  sim time per run:    {statistics.mean(sims):.1f} s (mean)")
    print(f"  wall per run:        {statistics.mean(walls):.2f} s (mean, in its worker)")
    print(f"  spawn->heartbeat:    {statistics.mean(starts):.2f} s (mean)")
    ecpu = [float(x["emulator_cpu"]) for x in rows if x.get("emulator_cpu")]
    ccpu = [float(x["client_cpu"]) for x in rows if x.get("client_cpu")]
    if ecpu:
        print(f"  emulator CPU/run:    {statistics.mean(ecpu):.2f} s (mean; fork launcher only)")
    if ccpu:
        print(f"  client CPU/run:      {statistics.mean(ccpu):.2f} s (mean: MAVLink client + judging)")
    print(f"  outcomes:            {outcomes}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
