#!/usr/bin/env python3
"""Fly the emulator with MAVSDK: take off, fly 20 m north, come back, land.

    sitl run &                         # in another terminal
    python tools/examples/mavsdk_fly.py [--instance N] [--alt 5] [--dist 20]

Uses the native ``mavsdk`` package (pip install mavsdk; included in the test extra). The
vehicle's API link sends to 127.0.0.1:14540+N, where this script listens, as it would for
PX4 SITL. Exit code 0 when the vehicle has landed and disarmed again. At real time the
whole flight takes about 80 s: as in PX4, the return first climbs to RTL_RETURN_ALT (60 m
by default), so the return and landing alone take about 70 s.
"""
from __future__ import annotations

import argparse
import asyncio
import math
import sys

from mavsdk import ComponentType, Configuration
from mavsdk.asyncio import Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

# A copy-paste user example: self-contained (no sitl import), so a small-offset sphere
# here rather than sitl.model.frames.Home.
EARTH_R = 6378137.0  # [m] WGS-84 equatorial radius (small offsets only)
STEP_TIMEOUT = 60.0  # [s wall] default limit of each step but the return
# the vehicle's parameters that set how long PX4's return (RTL) takes
RTL_PARAMS = ("RTL_RETURN_ALT", "RTL_LAND_DELAY", "MPC_Z_V_AUTO_UP", "MPC_Z_V_AUTO_DN",
              "MPC_XY_CRUISE", "MPC_LAND_ALT2", "MPC_LAND_SPEED")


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


async def return_time(param: ParamAsync, alt: float, dist: float) -> float | None:
    """Expected duration [s] of a return from ``alt`` m above home, ``dist`` m away, from the
    vehicle's own parameters: climb to RTL_RETURN_ALT at MPC_Z_V_AUTO_UP, fly home at
    MPC_XY_CRUISE, descend at MPC_Z_V_AUTO_DN, the last MPC_LAND_ALT2 at MPC_LAND_SPEED,
    plus RTL_LAND_DELAY. None if a parameter cannot be read."""
    try:
        p = {name: await param.get_param_float(name) for name in RTL_PARAMS}
    except Exception:  # noqa: BLE001 - an older or different vehicle: use the fallback
        return None
    h = max(alt, p["RTL_RETURN_ALT"])
    return ((h - alt) / p["MPC_Z_V_AUTO_UP"] + dist / p["MPC_XY_CRUISE"]
            + h / p["MPC_Z_V_AUTO_DN"] + p["MPC_LAND_ALT2"] / p["MPC_LAND_SPEED"]
            + max(0.0, p["RTL_LAND_DELAY"]))


async def fly(instance: int, alt: float, dist: float, timeout: float | None) -> None:
    conf = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(conf) as mavsdk:
        await mavsdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
        system = await mavsdk.first_autopilot(timeout_s=10)
        if system is None:
            hint = "sitl run" + (f" --instance {instance}" if instance else "")
            raise SystemExit(f"mavsdk_fly: no vehicle found on udp port {14540 + instance} "
                             f"within 10 s (is `{hint}` running?)")
        tel, action = TelemetryAsync(system), ActionAsync(system)
        step = timeout or STEP_TIMEOUT
        print("connected; waiting for a global position and home")
        await wait_for(tel.subscribe_health(),
                       lambda h: h.is_global_position_ok and h.is_home_position_ok,
                       step, "health")
        home = await wait_for(tel.subscribe_position(), lambda p: True, step, "position")
        t_return = await return_time(ParamAsync(system), alt, dist)

        await action.set_takeoff_altitude(alt)
        print(f"arming, taking off to {alt} m")
        await action.arm()
        await action.takeoff()
        await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > alt - 0.5,
                       step, "take-off altitude")

        lat = home.latitude_deg + math.degrees(dist / EARTH_R)
        print(f"flying {dist} m north")
        await action.goto_location(lat, home.longitude_deg, home.absolute_altitude_m + alt, 0.0)
        await wait_for(tel.subscribe_position(),
                       lambda p: abs(p.latitude_deg - lat) * math.radians(1) * EARTH_R < 1.0,
                       step, "the goto point")

        # PX4 climbs to RTL_RETURN_ALT before it returns: at real time this step is the
        # longest, so its limit is twice the expected time plus a margin (wall time: the
        # emulator may also run faster, --speed, which only shortens it).
        if t_return is None:
            print("returning and landing")
        else:
            print(f"returning and landing (RTL climbs to RTL_RETURN_ALT first: about "
                  f"{t_return:.0f} s at real time)")
        limit = timeout or (30.0 + 2.0 * t_return if t_return is not None else 240.0)
        await action.return_to_launch()
        await wait_for(tel.subscribe_in_air(), lambda in_air: not in_air, limit, "touchdown")
        await wait_for(tel.subscribe_armed(), lambda armed: not armed, step, "disarm")
        p = await wait_for(tel.subscribe_position(), lambda p: True, step, "position")
        print(f"landed {p.relative_altitude_m:.2f} m above home; done")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Fly the sitl emulator with MAVSDK.")
    ap.add_argument("--instance", type=int, default=0, help="emulator instance (default 0)")
    ap.add_argument("--alt", type=float, default=5.0, help="take-off altitude [m] (default 5)")
    ap.add_argument("--dist", type=float, default=20.0, help="distance north [m] (default 20)")
    ap.add_argument("--timeout", type=float, default=None,
                    help="wall seconds to wait for each step (default 60, and for the return "
                         "twice the time the vehicle's RTL parameters give plus 30 s)")
    a = ap.parse_args(argv)
    asyncio.run(fly(a.instance, a.alt, a.dist, a.timeout))
    return 0


if __name__ == "__main__":
    sys.exit(main())
