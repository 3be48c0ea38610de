"""The clocks alone (no vehicle, no sockets): real-time pacing against absolute deadlines,
catch-up after a stall, as-fast-as-possible yielding, chunk sizes."""
import asyncio
import time

import pytest

from sitl.clock import MAX_CHUNK_US, MaxSpeedClock, RealTimeClock, _round_chunk, make_clock


async def _drive(clock, sim_s, dt_us=1000, work=None):
    """The app's loop shape with a stand-in workload. Returns (sim_s, wall_s, lateness):
    lateness[k] = how far behind its deadline [s] chunk k started."""
    t = 0
    clock.start(t, dt_us)
    w0 = time.perf_counter()
    end = int(sim_s * 1e6)
    late = []
    while t < end:
        late.append(time.perf_counter() - w0 - t / (clock.speed or 1) / 1e6)
        t = clock.next_target(t)
        if work:
            work(t)
        await clock.wait(t)
    return t / 1e6, time.perf_counter() - w0, late


def _median(xs):
    return sorted(xs)[len(xs) // 2]


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_realtime_no_drift(speed):
    # 2 s of wall time. Sleeping one chunk per chunk drifts by the sleep's lateness (~0.1 ms
    # a chunk: 50 ms over 500 chunks at speed 1); deadline pacing keeps the typical lateness
    # flat. Medians, so that one stall of a busy machine does not decide the outcome.
    clock = RealTimeClock(speed)
    spin = lambda t: sum(range(2000))  # noqa: E731 - a little CPU per chunk
    sim, wall, late = asyncio.run(_drive(clock, 2.0 * speed, work=spin))
    n = max(10, len(late) // 10)
    first, last = _median(late[:n]), _median(late[-n:])
    assert last < 0.003 and last - first < 0.002, (first, last)
    assert min(late) > -1e-3  # never ahead of real time
    assert sim / wall == pytest.approx(speed, rel=0.05)


def test_realtime_catches_up_after_stall():
    clock = RealTimeClock(1.0)
    stalled = []

    def work(t):
        if t >= 300_000 and not stalled:
            stalled.append(t)
            time.sleep(0.3)  # the process stalls for 300 ms (GC, swap, a busy neighbour)

    sim, wall, late = asyncio.run(_drive(clock, 1.5, work=work))
    assert stalled
    assert clock.late_chunks > 0 and clock.max_lag_s >= 0.25
    assert max(late) >= 0.25
    # the lost 300 ms were caught up: by the end, chunks start on schedule again
    assert _median(late[-50:]) < 0.003, late[-50:]


def test_maxspeed_does_not_sleep_but_yields():
    clock = MaxSpeedClock()
    ticks = []

    async def other():
        while True:
            ticks.append(1)
            await asyncio.sleep(0)

    async def main():
        task = asyncio.create_task(other())
        sim, wall, _ = await _drive(clock, 20.0)
        task.cancel()
        return sim, wall

    sim, wall = asyncio.run(main())
    chunks = int(20.0e6 / clock.chunk_us)
    assert wall < 1.0  # 20 s of sim with no work: no pacing at all
    assert len(ticks) >= chunks - 1  # the loop ran other tasks between every chunk


def test_chunks_are_whole_steps_and_divide_50hz():
    assert _round_chunk(4000, 1000) == 4000
    assert _round_chunk(8000, 1000) == 5000        # not 8 ms: 20 ms periods stay exact
    assert _round_chunk(500, 1000) == 1000         # at least one step
    assert _round_chunk(1e9, 1000) == MAX_CHUNK_US
    assert _round_chunk(9000, 3333) % 3333 == 0    # a step that does not divide 10 ms
    c = RealTimeClock(1.0)
    c.start(0, 1000)
    assert c.chunk_us == 4000 and c.next_target(0) == 4000 and c.next_target(4000) == 8000
    assert c.next_target(4500) == 8000             # back on the grid


def test_make_clock_and_bad_speed():
    assert isinstance(make_clock(None), MaxSpeedClock)
    assert make_clock(2.5).speed == 2.5
    one, fleet = make_clock(1.0), make_clock(1.0, vehicles=20)
    one.start(0, 1000)
    fleet.start(0, 1000)
    assert one.chunk_us == 4000 and fleet.chunk_us == 10000
    for bad in (0, -1.0):
        with pytest.raises(ValueError):
            RealTimeClock(bad)
