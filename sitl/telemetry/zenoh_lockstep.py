"""Lockstep grants over Zenoh (sitl/lockstep.py): the same gate as MAVLink's
MAV_CMD_SIM_GRANT, for a client that drives the emulator on Zenoh.

| key                           | put by   | payload                                       |
|-------------------------------|----------|-----------------------------------------------|
| sitl/<sysid>/lockstep/grant   | client   | sim time to run until [ms since boot], text   |
| sitl/<sysid>/lockstep/reached | emulator | {"t_ms": sim time reached [ms]}, once there   |

A grant of a time already passed is answered at once (a barrier).

Zenoh calls the subscriber on its own thread: the grant is handed to the app's event loop
(`call_soon_threadsafe`), where the gate lives. What the emulator publishes at the horizon
(pose, motors ...) is put before the ``reached`` answer.
"""
from __future__ import annotations

from typing import Callable

from sitl.telemetry.zenoh_bridge import dumps


class ZenohLockstep:
    """``gate``: the app's `sitl.lockstep.Lockstep`; ``now_us()``: sim time now [us];
    ``loop``: the asyncio loop the app runs on."""

    def __init__(self, session, sysid: int, gate, now_us: Callable[[], int], loop):
        self.gate, self.now_us, self.loop = gate, now_us, loop
        self.bad = 0
        base = f"sitl/{sysid}/lockstep/"
        self._reached = session.declare_publisher(base + "reached")
        self._sub = session.declare_subscriber(base + "grant", self._on_sample)

    def _on_sample(self, sample) -> None:   # a Zenoh thread
        try:
            ms = float(sample.payload.to_string())
        except (ValueError, UnicodeDecodeError):
            self.bad += 1
            return
        if not 0 <= ms < 2 ** 53:   # NaN, negative, absurd: refused, nothing changes
            self.bad += 1
            return
        try:
            self.loop.call_soon_threadsafe(self._grant, int(ms))
        except RuntimeError:   # the loop is closed: the emulator is stopping
            pass

    def _grant(self, ms: int) -> None:
        if self.gate.grant(ms * 1000, self.now_us(), self._answer):
            self._answer(self.now_us())

    def _answer(self, t_us: int) -> None:
        if self._reached is not None:
            self._reached.put(dumps({"t_ms": t_us // 1000}))

    def close(self) -> None:
        if self._sub is not None:
            self._sub.undeclare()
            self._reached.undeclare()
            self._sub = self._reached = None
