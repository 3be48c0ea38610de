#!/usr/bin/env python3
"""COMMAND_LONG -> COMMAND_ACK round-trip latency on loopback.

Starts the emulator (``python -m sitl run --instance N --speed S --no-zenoh --no-log``)
unless --no-spawn, waits for its first HEARTBEAT on the API link, then sends --n
COMMAND_LONGs (MAV_CMD_SET_MESSAGE_INTERVAL for SYSTEM_TIME to its default rate: a
command that is ACCEPTED and changes nothing) from an ephemeral UDP port to the vehicle's
API port 14580+N, one at a time, and times each ACK (wall clock, perf_counter).

    python tools/ack_latency.py --instance 9 --n 2000
prints p50 / p90 / p99 / max in ms and exits 1 if p99 exceeds --limit-ms (default 5).
"""
from __future__ import annotations

import argparse
import os
import signal
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

REPO = Path(__file__).resolve().parent.parent
ACK_ID = mav.MAVLINK_MSG_ID_COMMAND_ACK


def _is_ack(data: bytes) -> bool:
    # cheap pre-filter on the raw v2 header (msgid bytes 7..9) before a full parse
    return len(data) > 10 and data[0] == 0xFD and data[7] == ACK_ID and data[8] == 0 \
        and data[9] == 0


def measure(instance: int, n: int, timeout_s: float = 1.0) -> tuple[list[float], int]:
    sysid = 1 + instance
    target = ("127.0.0.1", 14580 + instance)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    tx = mav.MAVLink(None, srcSystem=245, srcComponent=190)
    rx = mav.MAVLink(None)
    rx.robust_parsing = True
    # Discovery: a heartbeat from us makes us a peer; wait for the vehicle's heartbeat.
    deadline = time.monotonic() + 30.0
    sock.settimeout(0.2)
    seen = False
    while not seen and time.monotonic() < deadline:
        sock.sendto(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(tx), target)
        try:
            while True:
                data, _ = sock.recvfrom(4096)
                # telemetry datagrams pack several frames: parse them all
                if any(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == sysid
                       for m in rx.parse_buffer(data) or []):
                    seen = True
                    break
        except socket.timeout:
            pass
    if not seen:
        raise SystemExit(f"no HEARTBEAT from sysid {sysid} on {target}")
    cmd = mav.MAVLink_command_long_message(
        sysid, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
        mav.MAVLINK_MSG_ID_SYSTEM_TIME, 0, 0, 0, 0, 0, 0)
    lat: list[float] = []
    lost = 0
    sock.settimeout(timeout_s)
    for _ in range(n):
        frame = cmd.pack(tx)
        tx.seq = (tx.seq + 1) & 0xFF
        t0 = time.perf_counter()
        sock.sendto(frame, target)
        got = False
        try:
            while not got:
                data, _ = sock.recvfrom(4096)
                if not _is_ack(data):
                    continue
                for m in rx.parse_buffer(data) or []:
                    if m.get_type() == "COMMAND_ACK" and m.command == cmd.command:
                        got = True
        except socket.timeout:
            lost += 1
            continue
        lat.append((time.perf_counter() - t0) * 1000.0)
        time.sleep(0.002)  # ~300 commands/s: a realistic client, not a flood
    sock.close()
    return lat, lost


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
