#!/usr/bin/env python3
"""Cost of the motor estimator (issue 14) on the vehicle tick, in one process: a vehicle
hovering at 10 m is ticked in alternating blocks with FD_EST_EN 1 and 0 (same process,
same state, interleaved so machine load hits both alike); prints the CPU time per tick of
each and the ratio.

    python tools/bench_diagnosis.py [--seconds 20] [--blocks 10]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tests.diag_flights import hover  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=20.0, help="sim seconds per setting")
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--mode", type=int, default=0, help="CTL_FTC_MODE during the run")
    a = ap.parse_args()
    v = hover(0, params={"CTL_FTC_MODE": a.mode})
    per = a.seconds / a.blocks
    cpu = {0: 0.0, 1: 0.0}
    ticks = {0: 0, 1: 0}
    for _ in range(a.blocks):
        for en in (1, 0):
            v.params.set("FD_EST_EN", en)
            n = int(round(per / v.dt))
            t0 = time.process_time()
            v.run_until(v.t_us + n * v.dt_us)
            cpu[en] += time.process_time() - t0
            ticks[en] += n
    on, off = cpu[1] / ticks[1] * 1e6, cpu[0] / ticks[0] * 1e6
    print(f"tick with estimator {on:.2f} us, without {off:.2f} us: "
          f"+{100.0 * (on - off) / off:.1f} % (CTL_FTC_MODE {a.mode}, {ticks[1]} ticks each)")


if __name__ == "__main__":
    main()
