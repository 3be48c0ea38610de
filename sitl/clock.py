"""Sim-time pacing: one interface, two implementations.

The app advances every vehicle in *chunks* of sim time: ``target = clock.next_target(t)``,
run the physics up to ``target``, serve I/O, then ``await clock.wait(target)``. Everything
that matters for the trajectory (physics steps, stream and log schedules, timed inputs) is
counted in sim time, so the clock only decides *when in wall time* a chunk runs, never what
happens in it: the same config, seed and timed inputs give the same trajectory at any speed.

- `RealTimeClock(speed)`: sim time advances at ``speed`` x wall time. Each chunk has an
  absolute wall deadline ``w0 + (target - t0) / speed``; we sleep until it. A late chunk
  (a stall, a GC pause, a burst of traffic) is not slept after, so the schedule catches up
  instead of drifting: the long-run sim/wall ratio is exactly ``speed`` as long as the CPU
  keeps up on average.
- `MaxSpeedClock()`: never sleeps; yields to the asyncio loop once per chunk so the MAVLink
  endpoint and Zenoh still get served.

Times: sim time in integer microseconds (``t_us``), wall time in seconds of
``time.perf_counter()``.
"""
from __future__ import annotations

import asyncio
import time

#: Wall-time length of one chunk at real-time pacing [s]. Short enough that datagrams are
#: answered within a few ms (they wait while a chunk computes); long enough that the fixed
#: per-chunk costs (stream checks, one loop iteration) stay small.
REALTIME_CHUNK_WALL_S = 0.004
#: The same for a process running several vehicles: per-chunk costs scale with the count,
#: so longer chunks buy vehicles per core (a chunk of N vehicles computes longer anyway).
FLEET_CHUNK_WALL_S = 0.010
#: Longest chunk of sim time [us]. Streams get one poll per chunk, so the app also caps
#: the chunk at the period of the fastest stream any link has (`Clock.fit`): with the
#: default rates (50 Hz at most) a chunk is 20 ms at high speed, and a client that asks for
#: 100 Hz gets 10 ms chunks, so every rate holds at any speed factor.
MAX_CHUNK_US = 20_000
#: Chunk of sim time at --speed max [us] (before that cap).
MAXSPEED_CHUNK_US = 20_000


#: Chunks divide this [us] where they can (the 20 ms period of the 50 Hz streams), for
#: even spacing of the most common stream rates.
ALIGN_US = 20_000


def _round_chunk(chunk_us: float, dt_us: int) -> int:
    """A chunk is a whole number of physics steps, at least one, at most `MAX_CHUNK_US`,
    and where possible a divisor of `ALIGN_US`, so that 50 Hz schedules fall on chunk ends
    (streams are polled once per chunk: a 12 ms chunk would space 50 Hz messages 12/24 ms
    apart, although their mean rate holds)."""
    limit = min(chunk_us, MAX_CHUNK_US)
    best = 0
    n = 1
    while n * dt_us <= limit:
        if ALIGN_US % (n * dt_us) == 0:
            best = n * dt_us
        n += 1
    if best:
        return best
    return max(1, int(limit // dt_us)) * dt_us


class Clock:
    """Interface. ``speed`` is the sim/wall factor, or None for as-fast-as-possible."""

    speed: float | None = None
    chunk_us: int = MAXSPEED_CHUNK_US
    _want_us: float = MAXSPEED_CHUNK_US   # [us] the chunk this clock asks for (before caps)
    _fastest_us: int = MAX_CHUNK_US       # [us] the fastest stream's period (`fit`)
    _dt_us: int = 0                       # [us] the physics step; 0 until started

    def start(self, t_us: int, dt_us: int) -> None:
        """Anchor sim time ``t_us`` to wall time now; ``dt_us`` is the physics step [us]."""
        raise NotImplementedError

    def fit(self, fastest_us: int) -> None:
        """Chunks no longer than ``fastest_us`` [us], the shortest stream period of any
        link (a stream faster than the chunk would lose its rate). Takes effect at once;
        the chunk grid of the smaller chunk contains the larger one's ends."""
        self._fastest_us = max(1, int(fastest_us))
        if self._dt_us:
            self._set_chunk()

    def _set_chunk(self) -> None:
        self.chunk_us = _round_chunk(min(self._want_us, self._fastest_us), self._dt_us)

    def next_target(self, t_us: int) -> int:
        """Sim time [us] the next chunk runs up to (> ``t_us``; on the chunk grid)."""
        return (t_us // self.chunk_us + 1) * self.chunk_us

    async def wait(self, target_us: int) -> None:
        """Return when wall time has reached sim time ``target_us`` (or at once)."""
        raise NotImplementedError

    def lag_s(self, t_us: int) -> float:
        """How far wall time is ahead of sim time ``t_us`` [s of wall]; 0 at max speed."""
        return 0.0

    def describe(self) -> str:
        return "max" if self.speed is None else f"{self.speed:g}x real time"


class RealTimeClock(Clock):
    """Sim time = ``speed`` x wall time, paced in chunks against absolute deadlines."""

    def __init__(self, speed: float = 1.0, wall=time.perf_counter,
                 chunk_wall_s: float = REALTIME_CHUNK_WALL_S):
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed!r}")
        self.speed = float(speed)
        self.chunk_wall_s = chunk_wall_s
        self._wall = wall
        self._t0_us = 0
        self._w0 = 0.0
        self.chunk_us = MAXSPEED_CHUNK_US
        self.late_chunks = 0       # chunks that started after their deadline
        self.max_lag_s = 0.0       # worst lag seen [s of wall]

    def start(self, t_us: int, dt_us: int) -> None:
        self._want_us = min(MAX_CHUNK_US, self.chunk_wall_s * 1e6 * self.speed)
        self._dt_us = dt_us
        self._set_chunk()
        self._t0_us = t_us
        self._w0 = self._wall()

    def deadline(self, t_us: int) -> float:
        """Wall time [s] at which sim time ``t_us`` is due."""
        return self._w0 + (t_us - self._t0_us) / (self.speed * 1e6)

    def lag_s(self, t_us: int) -> float:
        return self._wall() - self.deadline(t_us)

    async def wait(self, target_us: int) -> None:
        delay = self.deadline(target_us) - self._wall()
        if delay > 0:
            await asyncio.sleep(delay)
        else:
            # Behind schedule: run the next chunk at once (catch up) but still let the
            # event loop serve sockets.
            self.late_chunks += 1
            if -delay > self.max_lag_s:
                self.max_lag_s = -delay
            await asyncio.sleep(0)


class MaxSpeedClock(Clock):
    """As fast as possible: no sleeping, one loop yield per chunk."""

    speed = None

    def __init__(self, chunk_us: int = MAXSPEED_CHUNK_US):
        self._want_us = chunk_us
        self.chunk_us = chunk_us

    def start(self, t_us: int, dt_us: int) -> None:
        self._dt_us = dt_us
        self._set_chunk()

    async def wait(self, target_us: int) -> None:
        await asyncio.sleep(0)


def make_clock(speed: float | None, vehicles: int = 1) -> Clock:
    """``speed`` None -> `MaxSpeedClock`, else `RealTimeClock(speed)` with chunks sized for
    the number of vehicles the process runs."""
    if speed is None:
        return MaxSpeedClock()
    return RealTimeClock(speed, chunk_wall_s=REALTIME_CHUNK_WALL_S if vehicles <= 1
                         else FLEET_CHUNK_WALL_S)
