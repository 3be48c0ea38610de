"""Helpers for the in-process flight tests (tests/test_flight_*.py, test_commander_*.py):
build a Vehicle from the default config, run it in sim time, wait on predicates."""
from __future__ import annotations

import math

from sitl.config import load_config
from sitl.vehicle import Vehicle


def make_vehicle(params: dict | None = None, overrides: dict | None = None) -> Vehicle:
    v = Vehicle(load_config(overrides=overrides))
    for k, val in (params or {}).items():
        assert v.params.set(k, val) is None
    return v


def run_for(v: Vehicle, seconds: float, each=None) -> None:
    """Advance ``seconds`` of sim time, calling each(v) after every tick if given."""
    end = v.t_us + int(round(seconds * 1e6))
    if each is None:
        v.run_until(end)
        return
    while v.t_us < end:
        v.tick()
        each(v)


def wait_until(v: Vehicle, pred, timeout: float) -> float:
    """Tick until pred(v) holds; return the sim time waited [s]; fail after timeout [s]."""
    t0 = v.t_us
    end = t0 + int(timeout * 1e6)
    while not pred(v):
        if v.t_us >= end:
            raise AssertionError(f"condition not met within {timeout} s of sim time")
        v.tick()
    return (v.t_us - t0) / 1e6


def hover_at(alt: float = 10.0, params: dict | None = None, settle: float = 6.0) -> Vehicle:
    """A vehicle armed, taken off to ``alt`` [m] and settled in Hold."""
    v = make_vehicle(params)
    run_for(v, 0.2)
    assert v.commander.arm().ok
    assert v.commander.takeoff(alt).ok
    wait_until(v, lambda v: v.commander.mode.name == "HOLD", 30.0)
    run_for(v, settle)
    return v


def tilt(v: Vehicle) -> float:
    """Angle between body z and the vertical [rad]."""
    qw, qx, qy, qz = v.state.q_frd_ned
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))


def kinds(v: Vehicle, kind: str) -> list:
    return [e for e in v.events if e.kind == kind]


class FlightWatch:
    """Call once per tick (``run_for(v, T, watch)``): worst tilt in the air [rad], worst sink
    below the start [m], worst horizontal offset from the start [m], and the speed of every
    touchdown [m/s]."""

    def __init__(self, v: Vehicle) -> None:
        self.x0, self.y0, self.z0 = v.state.pos_ned
        self.tilt = self.sink = self.xy = 0.0
        self.touchdowns: list[float] = []
        self._was_on_ground = v.state.on_ground

    def __call__(self, v: Vehicle) -> None:
        x, y, z = v.state.pos_ned
        if not v.state.on_ground:
            self.tilt = max(self.tilt, tilt(v))
        self.sink = max(self.sink, z - self.z0)
        self.xy = max(self.xy, math.hypot(x - self.x0, y - self.y0))
        if v.state.on_ground and not self._was_on_ground:
            self.touchdowns.append(v.model.touchdown_speed)
        self._was_on_ground = v.state.on_ground


def takeoff_figures(v: Vehicle, alt: float = 10.0, seconds: float = 12.0) -> tuple:
    """Arm, take off to ``alt`` [m] and fly ``seconds`` [s sim]: (overshoot [m], time from
    the command until the last moment outside alt +- 0.2 m [s])."""
    run_for(v, 0.5)
    assert v.commander.arm().ok and v.commander.takeoff(alt).ok
    h = []
    run_for(v, seconds, lambda v: h.append((v.t_us, -v.state.pos_ned[2])))
    t0 = h[0][0]
    t_out = max((t for t, a in h if abs(a - alt) > 0.2), default=t0)
    return max(a for _, a in h) - alt, (t_out - t0) / 1e6
