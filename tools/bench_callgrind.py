#!/usr/bin/env python3
"""Instructions per sim second of the default configuration, counted by callgrind: a
figure deaf to the machine's load (wall-clock benches on this machine class swing 30 %).

    python tools/bench_callgrind.py                    # default config, MAVLink, logs, Zenoh
    python tools/bench_callgrind.py --set physics.rate_hz=1000 --no-zenoh
    python tools/bench_callgrind.py --fleet 4          # four vehicles in one process

One in-process App (as `sitl run --speed max`: both MAVLink links at default rates, the
truth CSV, tlog and ULog, Zenoh) arms, takes off to 10 m and hovers. It is run twice under
valgrind, for ``--short`` and ``--long`` sim seconds; the difference of the two instruction
counts divided by the difference of the sim times is the steady cost per sim second
(start-up and imports cancel). Needs valgrind (Debian package ``valgrind``).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

REPO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")

CHILD = r"""
import sys, tempfile, shutil
sys.path.insert(0, {repo!r})
from sitl.app import App
from sitl.clock import MaxSpeedClock
from sitl.config import load_config
over = {over!r}
cfg = load_config(overrides=over)
logs = tempfile.mkdtemp(prefix="sitl-cg-")
app = App(cfg, MaxSpeedClock(), instance={inst}, log_dir=logs, zenoh={zenoh},
          count={fleet}, state_dir=tempfile.mkdtemp(prefix="sitl-cg-state-"))
for k, s in enumerate(app.slots):
    c = s.vehicle.commander
    app.at(100_000, c.arm)
    app.at(200_000, lambda c=c: c.takeoff(10.0))
app.run_sync(until_us=int({seconds} * 1e6))
app.close()
shutil.rmtree(logs, ignore_errors=True)
"""


def overrides(pairs: list[str]) -> dict:
    """``section.key=value`` pairs -> nested config overrides (values parsed as YAML)."""
    import yaml
    out: dict = {}
    for p in pairs:
        key, _, val = p.partition("=")
        sec, _, name = key.partition(".")
        out.setdefault(sec, {})[name] = yaml.safe_load(val)
    return out


def instructions(seconds: float, a) -> int:
    """Total instructions of one child run of ``seconds`` sim seconds."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cg.out")
        code = CHILD.format(repo=REPO, over=overrides(a.set), inst=a.instance,
                            zenoh=not a.no_zenoh, fleet=a.fleet, seconds=seconds)
        env = dict(os.environ, SITL_STATE_DIR=os.path.join(tmp, "state"))
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        sys.executable, "-c", code], check=True, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        text = open(out).read()
    return int(re.search(r"^(?:summary|totals): (\d+)", text, re.M).group(1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--short", type=float, default=4.0, help="sim seconds of the short run")
    ap.add_argument("--long", type=float, default=12.0, help="sim seconds of the long run")
    ap.add_argument("--set", action="append", default=[], metavar="SEC.KEY=VALUE",
                    help="config override, e.g. physics.rate_hz=1000 (repeatable)")
    ap.add_argument("--no-zenoh", action="store_true")
    ap.add_argument("--fleet", type=int, default=1, help="vehicles in the one process")
    ap.add_argument("--instance", type=int, default=200)
    ap.add_argument("--json", metavar="FILE")
    a = ap.parse_args()
    lo, hi = instructions(a.short, a), instructions(a.long, a)
    per_s = (hi - lo) / (a.long - a.short)
    res = {"instructions_per_sim_s": round(per_s), "per_vehicle": round(per_s / a.fleet),
           "startup_instructions": round(lo - per_s * a.short), "set": a.set,
           "zenoh": not a.no_zenoh, "fleet": a.fleet}
    print(json.dumps(res, indent=1))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
