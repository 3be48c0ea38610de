#!/usr/bin/env python3
"""Which physics rate and integrator are accurate enough? The square mission flown
in-process at several rates with RK4 and the midpoint rule RK2, each compared with the same
flight integrated by RK4 at 10 kHz (docs/integrator.md has the figures).

    python tools/physics_rate_study.py                 # 2000, 1000, 500, 400, 250 Hz
    python tools/physics_rate_study.py --rates 500 --integrator rk2 --json out.json
    python tools/physics_rate_study.py --rates 500,250 --integrator rk4,rk2

``--integrator``: the candidates' ``physics.integrator`` (the fused steps of the hot path,
`sitl.model.rk4`), comma-separated (default both); each is flown at each rate against the
same references, which are always RK4 at 10 kHz.

The controller runs at its own rates in every flight (position 50 Hz, attitude 250 Hz, the
rate loop and allocation at ``--rate-loop`` Hz, default: the candidate's physics rate), its
outputs held between updates, so the reference differs from a candidate only in how finely
the plant is integrated. Compared at every 10 ms of sim time over take-off, the 20 m square
at 10 m and the hover after it: the largest position difference [m] and the largest
attitude difference [deg] (angle of the relative rotation). The accuracy bound of issue 17:
< 1 mm and < 0.1 deg. Cost: physics steps per sim second (the tick's cost is close to
proportional, every part but the 50 Hz outer loop running once per step).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sitl.api import MissionItem  # noqa: E402
from sitl.app import App  # noqa: E402
from sitl.clock import MaxSpeedClock  # noqa: E402
from sitl.config import load_config  # noqa: E402
from sitl.model.rk4 import INTEGRATORS  # noqa: E402

REF_HZ = 10_000
SAMPLE_HZ = 100            # [Hz] comparison samples (a divisor of every rate studied)
SQUARE = ((20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0))   # [m] north, east
ALT = 10.0                 # [m]
T_END_S = 60.0             # [s sim] take-off ~8 s, square ~30 s, then hover
POS_LIMIT_M, ATT_LIMIT_DEG = 1e-3, 0.1


def fly_square(physics_hz: int, rate_loop_hz: int, t_end_s: float = T_END_S,
               integrator: str = "rk4"):
    """Samples (t_us, pos_ned, q_frd_ned) every 10 ms of the square mission flown with
    ``integrator`` (rk4 | rk2) at ``physics_hz`` and the rate loop at ``rate_loop_hz``;
    also the CPU time [s]."""
    cfg = load_config(overrides={"physics": {"rate_hz": physics_hz, "integrator": integrator},
                                 "control": {"rate_rate_hz": rate_loop_hz}})
    app = App(cfg, MaxSpeedClock(), instance=170, mavlink=False)   # no sockets, no state
    v = app.slots[0].vehicle
    c = v.commander
    items = [MissionItem(0, 6, 22, z=ALT)]   # NAV_TAKEOFF, then the square
    for k, (n, e) in enumerate(SQUARE, start=1):
        lat, lon, _ = v.home.ned_to_lla(n, e, 0.0)
        items.append(MissionItem(k, 6, 16, param2=1.0, x=round(lat * 1e7),
                                 y=round(lon * 1e7), z=ALT))
    out = []
    s = v.state
    app.slots[0].add_sampler(SAMPLE_HZ, lambda: out.append((v.t_us, s.pos_ned, s.q_frd_ned)))
    app.at(100_000, lambda: c.mission_set(items))
    app.at(200_000, c.arm)
    app.at(300_000, lambda: c.mission_start(0))
    c0 = time.process_time()
    app.run_sync(until_us=int(t_end_s * 1e6))
    return out, time.process_time() - c0


def _angle_deg(q1, q2) -> float:
    """Angle of the rotation q1^-1 q2 [deg] (atan2 form: exact for tiny angles)."""
    w1, x1, y1, z1 = q1
    w2, x2, y2, z2 = q2
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    x = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
    y = w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2
    z = w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2
    return math.degrees(2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w)))


def compare(ref, cand) -> tuple[float, float, float]:
    """(max position difference [m], max attitude difference [deg], farthest north [m])
    over the samples both flights have at the same sim times."""
    by_t = {t: (p, q) for t, p, q in ref}
    dp = da = 0.0
    north = 0.0
    for t, p, q in cand:
        r = by_t.get(t)
        if r is None:
            continue
        dp = max(dp, math.dist(p, r[0]))
        da = max(da, _angle_deg(q, r[1]))
        north = max(north, p[0])
    return dp, da, north


def study(rates, rate_loop_hz: int | None = None, t_end_s: float = T_END_S,
          integrators=("rk4",)) -> list[dict]:
    rows = []
    refs: dict[int, list] = {}
    for hz in rates:
        loop = rate_loop_hz or min(hz, 1000)
        if loop not in refs:
            refs[loop], _ = fly_square(REF_HZ, loop, t_end_s)
        for integrator in integrators:
            cand, cpu = fly_square(hz, loop, t_end_s, integrator)
            dp, da, north = compare(refs[loop], cand)
            rows.append({"integrator": integrator, "physics_hz": hz, "rate_loop_hz": loop,
                         "max_pos_diff_m": dp, "max_att_diff_deg": da,
                         "farthest_north_m": north, "cpu_s": round(cpu, 2),
                         "steps_per_sim_s": hz,
                         "within_bounds": dp < POS_LIMIT_M and da < ATT_LIMIT_DEG})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="2000,1000,500,400,250",
                    help="physics rates [Hz] to compare with 10 kHz (comma-separated)")
    ap.add_argument("--rate-loop", type=int, default=None,
                    help="rate-loop rate [Hz] of every flight (default: the candidate's "
                         "physics rate, at most 1000)")
    ap.add_argument("--seconds", type=float, default=T_END_S, help="sim seconds flown")
    ap.add_argument("--integrator", default="rk4,rk2",
                    help="the candidates' integrators, comma-separated: rk4, rk2 (the "
                         "reference is RK4 at 10 kHz)")
    ap.add_argument("--json", metavar="FILE")
    a = ap.parse_args(argv)
    methods = a.integrator.split(",")
    if not set(methods) <= set(INTEGRATORS):
        ap.error(f"--integrator: each of {INTEGRATORS}")
    rows = study([int(r) for r in a.rates.split(",")], a.rate_loop, a.seconds, methods)
    for r in rows:
        print(f"{r['integrator'].upper()} {r['physics_hz']:>5} Hz (rate loop {r['rate_loop_hz']} Hz): "
              f"max |dp| {r['max_pos_diff_m'] * 1e3:.4f} mm, max attitude "
              f"{r['max_att_diff_deg']:.2e} deg vs 10 kHz (flew {r['farthest_north_m']:.1f} m "
              f"north, {r['cpu_s']:.1f} s CPU); "
              f"{'within' if r['within_bounds'] else 'OUTSIDE'} 1 mm / 0.1 deg")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
