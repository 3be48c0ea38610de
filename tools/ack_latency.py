#!/usr/bin/env python3
"""COMMAND_LONG -> COMMAND_ACK round-trip latency on loopback.

Starts the emulator (``python -m sitl run --instance N --speed S --no-zenoh --no-log``)
unless --no-spawn, waits for its first HEARTBEAT on the API link, then sends --n
COMMAND_LONGs (MAV_CMD_SET_MESSAGE_INTERVAL for SYSTEM_TIME to its default rate: a
command that is ACCEPTED and changes nothing) with the shared client (`sitl.client`, on the
API link's 127.0.0.1:14540+N), one at a time, and times each ACK (wall clock, perf_counter).

    python tools/ack_latency.py --instance 9 --n 2000
prints p50 / p90 / p99 / max in ms and exits 1 if p99 exceeds --limit-ms (default 5).
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

# Every emulator this tool starts (and any App it builds) keeps its parameters, signing
# stamps and lock files in a temporary state dir, never in the user's ~/.local/state/sitl.
if not os.environ.get("SITL_STATE_DIR", "").startswith(tempfile.gettempdir()):
    os.environ["SITL_STATE_DIR"] = tempfile.mkdtemp(prefix="sitl-tool-state-")

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))


def measure(instance: int, n: int, timeout_s: float = 1.0) -> tuple[list[float], int]:
    """``n`` round trips, one at a time, over the shared client (`sitl.client`) on the API
    link (listening on 14540+N, as MAVSDK does); [ms] wall each, and how many got no ACK
    within ``timeout_s`` [s sim]."""
    from sitl.client import LinkError, VehicleClient, api_port
    c = VehicleClient(api_port(instance), 1 + instance)
    try:
        try:
            c.connect(home=False)
        except LinkError as e:
            raise SystemExit(f"ack_latency: {e}") from None
        lat: list[float] = []
        lost = 0
        for _ in range(n):
            t0 = time.perf_counter()
            try:
                c.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_SYSTEM_TIME,
                          check=False, sim_s=timeout_s)
            except LinkError:
                lost += 1
                continue
            lat.append((time.perf_counter() - t0) * 1000.0)
            c.sleep(0.002)  # ~300 commands/s at speed 1: a realistic client, not a flood
        return lat, lost
    finally:
        c.close()


def pct(xs: list[float], p: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(p / 100.0 * (len(s) - 1))))]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", type=int, default=9)
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--speed", default="1")
    ap.add_argument("--limit-ms", type=float, default=5.0)
    ap.add_argument("--no-spawn", action="store_true", help="measure a running emulator")
    a = ap.parse_args(argv)
    proc = None
    if not a.no_spawn:
        proc = subprocess.Popen([sys.executable, "-m", "sitl", "run", "--instance",
                                 str(a.instance), "--speed", a.speed, "--no-zenoh", "--no-log"],
                                cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        lat, lost = measure(a.instance, a.n)
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
    if not lat:
        print("no ACK received", file=sys.stderr)
        return 1
    p50, p90, p99 = pct(lat, 50), pct(lat, 90), pct(lat, 99)
    print(f"COMMAND_LONG -> COMMAND_ACK, {len(lat)} samples, {lost} lost, speed {a.speed}: "
          f"p50 {p50:.3f} ms  p90 {p90:.3f} ms  p99 {p99:.3f} ms  max {max(lat):.3f} ms  "
          f"mean {statistics.fmean(lat):.3f} ms")
    return 0 if p99 < a.limit_ms and lost == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
