#!/usr/bin/env python3
"""What the ULog costs: CPU per sim second of a whole emulator (MAVLink links, .tlog, truth
CSV, as `sitl run --speed max --no-zenoh` runs) with the ULog on (SDLOG_MODE 0, the
vehicle armed and hovering) and off (SDLOG_MODE -1), runs interleaved in one process so
that a loaded machine slows both alike; and the ULog's size per flight minute.

    python tools/bench_ulog.py                 # 3 x 2 runs of 60 s sim
    python tools/bench_ulog.py --seconds 120 --reps 5 --instance 127

Prints the best-of-reps CPU per sim second of each and the ratio (the cost), the file
size and its extrapolation to a 10-minute flight.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sitl.app import App  # noqa: E402
from sitl.clock import MaxSpeedClock  # noqa: E402
from sitl.config import load_config  # noqa: E402


def one_run(mode: int, seconds: float, instance: int) -> tuple[float, int, float]:
    """(CPU s per sim s over the hover, ULog bytes, ULog sim span s) of one run."""
    tmp = tempfile.mkdtemp(prefix="sitl-bench-ulog-")
    try:
        cfg = load_config(overrides={"params": {"SDLOG_MODE": mode, "NAV_DLL_ACT": 0}})
        app = App(cfg, MaxSpeedClock(), instance=instance, log_dir=tmp)
        v = app.slots[0].vehicle
        marks = {}
        app.at(500_000, lambda: (v.takeoff(10.0), v.arm()))
        app.at(10_000_000, lambda: marks.setdefault("t0", time.process_time()))
        app.at(int(seconds * 1e6), lambda: marks.setdefault("t1", time.process_time()))
        app.run_sync(until_us=int(seconds * 1e6) + 10_000)
        cpu = (marks["t1"] - marks["t0"]) / (seconds - 10.0) if seconds > 10.0 else 0.0
        files = list(Path(tmp).glob("*/*.ulg"))
        size = sum(f.stat().st_size for f in files)
        return cpu, size, seconds - 0.5
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="sim seconds per run")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--instance", type=int, default=127, help="ports of this instance")
    ap.add_argument("--one", type=int, choices=(-1, 0), default=None,
                    help="one run with this SDLOG_MODE and exit (for callgrind: count the "
                         "instructions of runs with -1 and 0, and of a --seconds 0.6 run for "
                         "the start-up)")
    a = ap.parse_args(argv)
    if a.one is not None:
        one_run(a.one, a.seconds, a.instance)
        return 0
    cpu = {-1: [], 0: []}
    size = span = 0
    for _ in range(a.reps):
        for mode in (-1, 0):
            c, s, sp = one_run(mode, a.seconds, a.instance)
            cpu[mode].append(c)
            if mode == 0:
                size, span = s, sp
    off, on = min(cpu[-1]), min(cpu[0])
    print(f"CPU per sim second: ULog off {off * 1e3:.1f} ms, on {on * 1e3:.1f} ms "
          f"(runs: off {[round(x * 1e3, 1) for x in cpu[-1]]}, on "
          f"{[round(x * 1e3, 1) for x in cpu[0]]})")
    print(f"ULog cost: {100 * (on / off - 1):+.1f} % CPU at --speed max")
    print(f"ULog size: {size} B for {span:.1f} s of flight = {size / span / 1e3:.1f} kB/s, "
          f"10 minutes: {size / span * 600 / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
