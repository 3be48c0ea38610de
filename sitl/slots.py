"""The parts of one run the app holds per vehicle (`Slot`: the vehicle, its MAVLink node,
Zenoh publisher, saved parameters, samplers on a sim-time schedule) and the placement and
log folder of a run. Used by `sitl.app`."""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from sitl.mavlink.node import MavlinkNode
    from sitl.telemetry.zenoh_bridge import VehiclePublisher
    from sitl.vehicle import Vehicle

#: Vehicles of one --count run stand in rows of `ROW_LEN` along east (config fleet.spacing).
ROW_LEN = 10


def placement(k: int, spacing: float) -> tuple[float, float]:
    """Local (north, east) offset [m] of the k-th vehicle of a process (k = 0 at home)."""
    return (spacing * (k // ROW_LEN), spacing * (k % ROW_LEN))


def new_run_dir(log_dir: str | Path, instance: int) -> Path:
    """A fresh folder ``<log_dir>/<UTC date-time>-i<instance>[-n]`` for one run's logs."""
    root = Path(log_dir)
    root.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    for n in itertools.count():
        d = root / (f"{stamp}-i{instance}" + (f"-{n}" if n else ""))
        try:
            d.mkdir()
            return d
        except FileExistsError:
            continue
    raise AssertionError("unreachable")


@dataclass
class _Sampler:
    next_us: int
    period_us: int
    fn: Callable[[], None]


@dataclass
class Slot:
    """One vehicle and everything attached to it."""

    vehicle: Vehicle
    node: MavlinkNode | None = None
    zpub: VehiclePublisher | None = None
    persist: object | None = None   # sitl.persist.ParamPersist (saved parameters)
    closers: list = field(default_factory=list)
    samplers: list[_Sampler] = field(default_factory=list)
    next_sample: int = 1 << 62

    def add_sampler(self, rate_hz: float, fn: Callable[[], None]) -> None:
        """Call ``fn()`` at ``rate_hz`` [Hz sim], exactly on the physics steps: the period
        is the whole number of steps nearest to 1 / rate (at least one), e.g. 100 Hz at
        250 Hz physics samples every 8 ms (125 Hz), never on an uneven 8/12 ms spacing."""
        dt = self.vehicle.dt_us
        period = max(1, int(round(1e6 / rate_hz / dt))) * dt
        self.samplers.append(_Sampler(self.vehicle.t_us, period, fn))
        self.next_sample = min(s.next_us for s in self.samplers)

    def run_to(self, t_us: int) -> None:
        """Advance the vehicle to sim time ``t_us``, sampling exactly on schedule."""
        v = self.vehicle
        while self.next_sample <= t_us:
            ts = self.next_sample
            v.run_until(ts)
            nxt = 1 << 62
            for s in self.samplers:
                if s.next_us <= ts:
                    s.fn()
                    s.next_us += s.period_us
                if s.next_us < nxt:
                    nxt = s.next_us
            self.next_sample = nxt
        v.run_until(t_us)
