#!/usr/bin/env python3
"""Print the emulator's Zenoh telemetry: ``<key> <json payload>`` per sample.

    python tools/zenoh_echo.py                     # instance 0: tcp/127.0.0.1:7447, sitl/**
    python tools/zenoh_echo.py --instance 2 --key 'sitl/*/status'
    python tools/zenoh_echo.py --stats             # messages per second per key instead

Connects as a Zenoh peer to the emulator's listening endpoint (multicast scouting off, so
nothing leaves loopback). Keys and payloads are described in README.md ("Zenoh telemetry").
A closed output (``| head``) ends it quietly.
"""
from __future__ import annotations

import argparse
import collections
import os
import signal
import sys
import threading
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Print sitl telemetry published on Zenoh.")
    ap.add_argument("--instance", type=int, default=0,
                    help="emulator instance: connect to tcp/127.0.0.1:7447+N (default 0)")
    ap.add_argument("--connect", metavar="ENDPOINT", default=None,
                    help="Zenoh endpoint to connect to instead (e.g. tcp/127.0.0.1:7447)")
    ap.add_argument("--key", default="sitl/**", help="key expression (default sitl/**)")
    ap.add_argument("--stats", action="store_true",
                    help="print the message rate of each key once a second instead")
    ap.add_argument("--count", type=int, default=0, help="exit after this many samples")
    a = ap.parse_args(argv)

    import zenoh

    endpoint = a.connect or f"tcp/127.0.0.1:{7447 + a.instance}"
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    done = threading.Event()
    counts: collections.Counter = collections.Counter()
    n = [0]
    lock = threading.Lock()

    closed = [False]  # stdout's reader went away (`| head`): stop, say nothing

    def out(*text) -> None:
        if closed[0]:
            return
        try:
            print(*text, flush=True)
        except BrokenPipeError:
            closed[0] = True
            done.set()

    def on_sample(sample) -> None:
        key = str(sample.key_expr)
        with lock:
            n[0] += 1
            if a.stats:
                counts[key] += 1
            else:
                out(key, sample.payload.to_string())
            if a.count and n[0] >= a.count:
                done.set()

    signal.signal(signal.SIGINT, lambda *_: done.set())
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    with zenoh.open(conf) as session:
        session.declare_subscriber(a.key, on_sample)
        print(f"# listening on {a.key} via {endpoint}", file=sys.stderr, flush=True)
        last = time.monotonic()
        while not done.wait(1.0 if a.stats else 0.2):
            if a.stats:
                now = time.monotonic()
                with lock:
                    snap, _ = dict(counts), counts.clear()
                line = "  ".join(f"{k}={v / (now - last):.1f}/s" for k, v in sorted(snap.items()))
                out(line or "(nothing yet)")
                last = now
    if closed[0]:  # the interpreter's final flush of stdout would fail again: point it away
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
