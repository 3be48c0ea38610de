#!/usr/bin/env python3
"""Fly the emulator with plain pymavlink: arm, take off, hold, land.

    sitl run &
    python tools/examples/pymavlink_takeoff.py [--instance N] [--alt 5]

Listens on 127.0.0.1:14540+N (the API link), as for PX4 SITL, and prints what it sees.
"""
from __future__ import annotations

import argparse
import sys
import time

from pymavlink import mavutil


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Fly the sitl emulator with pymavlink.")
    ap.add_argument("--instance", type=int, default=0)
    ap.add_argument("--alt", type=float, default=5.0, help="take-off altitude [m]")
    ap.add_argument("--timeout", type=float, default=60.0, help="wall seconds per step")
    a = ap.parse_args(argv)
    m = mavutil.mavlink_connection(f"udpin:0.0.0.0:{14540 + a.instance}",
                                   source_system=245, source_component=190)
    hb = m.wait_heartbeat(timeout=10)
    if hb is None:
        print("no heartbeat: is `sitl run` running?", file=sys.stderr)
        return 1
    print(f"vehicle sysid {m.target_system}, mode {m.flightmode}")

    def command(cmd, *params):
        p = list(params) + [0.0] * (7 - len(params))
        m.mav.command_long_send(m.target_system, 1, cmd, 0, *p)
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
        print(f"  command {cmd}: result {ack.result if ack else 'no ACK'}")
        return ack is not None and ack.result == 0

    def wait(pred, what):
        end = time.monotonic() + a.timeout
        while time.monotonic() < end:
            msg = m.recv_match(type=["GLOBAL_POSITION_INT", "EXTENDED_SYS_STATE", "HEARTBEAT"],
                               blocking=True, timeout=1)
            if msg is not None and pred(msg):
                return msg
        raise SystemExit(f"timed out waiting for {what}")

    ok = command(mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"),
                 float("nan"), a.alt)
    ok = command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) and ok
    if not ok:
        return 1
    wait(lambda g: g.get_type() == "GLOBAL_POSITION_INT" and g.relative_alt > (a.alt - 0.5) * 1000,
         "take-off altitude")
    print(f"at {a.alt} m, mode {m.flightmode}; landing")
    command(mavutil.mavlink.MAV_CMD_NAV_LAND)
    wait(lambda e: e.get_type() == "EXTENDED_SYS_STATE" and e.landed_state == 1, "touchdown")
    print("landed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
