#!/usr/bin/env python3
"""Fly the emulator with MAVSDK: take off, fly 20 m north, come back, land.

    sitl run &                         # in another terminal
    python tools/examples/mavsdk_fly.py [--instance N] [--alt 5] [--dist 20]

Uses the native ``mavsdk`` package (pip install mavsdk; included in the test extra). The
vehicle's API link sends to 127.0.0.1:14540+N, where this script listens, as it would for
PX4 SITL. Exit code 0 when the vehicle has landed and disarmed again.
"""
from __future__ import annotations

import argparse
import asyncio
import math
import sys

from mavsdk import ComponentType, Configuration
from mavsdk.asyncio import Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

# A copy-paste user example: self-contained (no sitl import), so a small-offset sphere
# here rather than sitl.model.frames.Home.
EARTH_R = 6378137.0  # [m] WGS-84 equatorial radius (small offsets only)


async def wait_for(gen, pred, timeout: float, what: str):
    """First item of the telemetry stream ``gen`` satisfying ``pred`` (wall timeout [s])."""
    async def first():
        async for x in gen:
            if pred(x):
                return x
    try:
        return await asyncio.wait_for(first(), timeout)
    except asyncio.TimeoutError:
        raise SystemExit(f"mavsdk_fly: timed out waiting for {what}") from None


async def fly(instance: int, alt: float, dist: float, timeout: float) -> None:
    conf = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(conf) as mavsdk:
        await mavsdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
        system = await mavsdk.first_autopilot(timeout_s=10)
        if system is None:
            raise SystemExit("mavsdk_fly: no vehicle found (is `sitl run` running?)")
        tel, action = TelemetryAsync(system), ActionAsync(system)
        print("connected; waiting for a global position and home")
        await wait_for(tel.subscribe_health(),
                       lambda h: h.is_global_position_ok and h.is_home_position_ok,
                       timeout, "health")
        home = await wait_for(tel.subscribe_position(), lambda p: True, timeout, "position")

        await action.set_takeoff_altitude(alt)
        print(f"arming, taking off to {alt} m")
        await action.arm()
        await action.takeoff()
        await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > alt - 0.5,
                       timeout, "take-off altitude")

        lat = home.latitude_deg + math.degrees(dist / EARTH_R)
        print(f"flying {dist} m north")
        await action.goto_location(lat, home.longitude_deg, home.absolute_altitude_m + alt, 0.0)
        await wait_for(tel.subscribe_position(),
                       lambda p: abs(p.latitude_deg - lat) * math.radians(1) * EARTH_R < 1.0,
                       timeout, "the goto point")

        print("returning and landing")
        await action.return_to_launch()
        await wait_for(tel.subscribe_in_air(), lambda in_air: not in_air, timeout, "touchdown")
        await wait_for(tel.subscribe_armed(), lambda armed: not armed, timeout, "disarm")
        p = await wait_for(tel.subscribe_position(), lambda p: True, timeout, "position")
        print(f"landed {p.relative_altitude_m:.2f} m above home; done")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Fly the sitl emulator with MAVSDK.")
    ap.add_argument("--instance", type=int, default=0, help="emulator instance (default 0)")
    ap.add_argument("--alt", type=float, default=5.0, help="take-off altitude [m] (default 5)")
    ap.add_argument("--dist", type=float, default=20.0, help="distance north [m] (default 20)")
    ap.add_argument("--timeout", type=float, default=60.0,
                    help="wall seconds to wait for each step (default 60)")
    a = ap.parse_args(argv)
    asyncio.run(fly(a.instance, a.alt, a.dist, a.timeout))
    return 0


if __name__ == "__main__":
    sys.exit(main())
