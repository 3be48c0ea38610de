#!/usr/bin/env python3
"""Benchmark the physics on one core; prints one line per benchmark:

    full: N steps/s
    simplified: N steps/s
    batch1000: N vehicle-steps/s
    control: N ticks/s          (commander + controller + allocation, no physics)

Rates are per CPU-second of this process, pinned to one core (the machine is shared).
Targets (issue 2): full >= 60,000 steps/s; batch >= 1,000,000 vehicle-steps/s at N = 1000.
Target (issue 3): control >= 150,000 ticks/s.
Each benchmark is a function in BENCHMARKS returning (rate, unit); add a line there for a
new one. Run from the repository root: ``python tools/bench_model.py [--seconds S]``.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
# One core: no BLAS threads, and the process pinned to one CPU where the OS allows it.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
if hasattr(os, "sched_setaffinity"):
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except OSError:
        pass

import numpy as np  # noqa: E402

from sitl.config import load_config  # noqa: E402
from sitl.model.batch import QuadrotorBatch  # noqa: E402
from sitl.model.airframe import Airframe  # noqa: E402
from sitl.model.physics import Quadrotor  # noqa: E402
from sitl.model.plant import plant_from_config  # noqa: E402

DT = 0.001  # [s]


def _timed(fn, seconds: float, repeats: int = 3) -> float:
    """Calls per second of fn(n), on this process's CPU time (the machine is shared: time
    other processes take is not ours). n grows until one run takes >= seconds / repeats;
    the best of `repeats` runs counts."""
    clock = time.process_time
    n, share = 100, seconds / repeats
    while True:
        t0 = clock()
        fn(n)
        el = clock() - t0
        if el >= share:
            break
        n = int(n * max(2.0, 1.2 * share / max(el, 1e-6)))
    best = n / el
    for _ in range(repeats - 1):
        t0 = clock()
        fn(n)
        best = max(best, n / max(clock() - t0, 1e-9))
    return best


def _airborne(model: str) -> Quadrotor:
    """Default config (rotor model on), in the air, tumbling slowly, motors busy."""
    q = plant_from_config(load_config(overrides={"physics": {"model": model}}))
    f = q.m * q.g / 4
    q.set_state(pos_nwu=(0.0, 0.0, 1e6), v_b=(1.0, -0.5, 0.2), omega_b=(0.1, 0.2, 0.3),
                f_rotor=(f,) * 4)
    return q


def _single(model: str, seconds: float):
    q = _airborne(model)
    f = q.m * q.g / 4
    cmds = [(f * (1 + 0.01 * math.sin(i)), f, f * (1 - 0.01 * math.sin(i)), f)
            for i in range(64)]

    def run(n):
        step = q.step
        for i in range(n):
            step(cmds[i & 63], DT)
    rate = _timed(run, seconds)
    assert not q.on_ground
    return rate, "steps/s"


def bench_full(seconds):
    return _single("full", seconds)


def bench_simplified(seconds):
    return _single("simplified", seconds)


def bench_batch1000(seconds):
    n = 1000
    af = Airframe.from_config(load_config())
    b = QuadrotorBatch(af, n)
    f = af.m * af.g / 4
    b.s[2] = 1e6
    b.s[10:13] = np.random.default_rng(0).uniform(-0.3, 0.3, (3, n))
    b.rotor_speed[:] = math.sqrt(f / af.k_f)
    b.on_ground[:] = False
    cmd = np.full((4, n), f)

    def run(k):
        for _ in range(k):
            b.step(cmd, DT)
    return _timed(run, seconds) * n, "vehicle-steps/s"


def bench_control(seconds):
    """Commander + controller + allocation per physics tick (no physics), hovering in Hold:
    outer loops at their configured rates, on states recorded in flight."""
    import copy

    from sitl.vehicle import Vehicle
    v = Vehicle(load_config())
    v.run_until(200_000)
    v.commander.arm()
    v.commander.takeoff(5.0)
    v.run_until(12_000_000)
    states = []
    for _ in range(64):
        v.run_until(v.t_us + 7_000)
        states.append(copy.copy(v.state))
    c, ctl, div = v.commander, v.controller, v._outer_div

    def run(n):
        cnt = 0
        upd, cupd, sp = ctl.update, c.update, c.sp
        t = v.t_us
        for i in range(n):
            st = states[i & 63]
            cnt -= 1
            outer = cnt <= 0
            if outer:
                cnt = div
                cupd(st, t, ctl.thrust)
            upd(st, sp, outer)
    rate = _timed(run, seconds)
    assert c.armed and c.mode.name == "HOLD"
    return rate, "ticks/s"


BENCHMARKS = [
    ("full", bench_full),
    ("simplified", bench_simplified),
    ("batch1000", bench_batch1000),
    ("control", bench_control),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="time per benchmark [s]")
    ap.add_argument("--only", default="", help="comma-separated benchmark names")
    args = ap.parse_args(argv)
    only = {s for s in args.only.split(",") if s}
    for name, fn in BENCHMARKS:
        if only and name not in only:
            continue
        rate, unit = fn(args.seconds)
        print(f"{name}: {rate:.0f} {unit}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
