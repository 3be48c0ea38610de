"""Lockstep: sim time advances only as far as a client has allowed (`sitl run --lockstep`).

A client *grants* sim time up to an absolute instant; the app runs every vehicle up to it
(at the clock's pace: --speed 1 or max alike), sends what is due there, then tells the
client the instant reached and waits for the next grant. Anything a client sends while the
run is paused at ``t`` is handled at exactly ``t``, so a script that only sends while paused
acts at exact sim times whatever its own latency: two runs of it are the same run, as PX4's
lockstep with its simulator. A grant at or before the present is a *barrier*: answered at
once, after everything the client sent before it (one socket is in order), so the client
knows it has all the answers before it grants more.

Over MAVLink: COMMAND_LONG `MAV_CMD_SIM_GRANT` (MAV_CMD_USER_1) param1 = the sim time to run
until [ms since boot] -> COMMAND_ACK IN_PROGRESS at once, then ACCEPTED with
``result_param2`` = the sim time reached [ms] (>= param1: the physics step's grid) once
reached. Over Zenoh: put the time [ms] on ``sitl/<sysid>/lockstep/grant``; the time reached
is put on ``sitl/<sysid>/lockstep/reached`` (docs/lockstep.md).

The gate is process-wide (all vehicles of a process share one sim time) and pure: no
clock, no I/O; the app asks it how far it may run and reports where it is.
"""
from __future__ import annotations

import heapq
import itertools
from typing import Callable

#: MAV_CMD_USER_1: "run until sim time param1 [ms]" (module doc).
MAV_CMD_SIM_GRANT = 31010


class Lockstep:
    """The horizon [us sim] the run may advance to, and the grants waiting for it."""

    def __init__(self, t_us: int = 0):
        self.horizon_us = t_us
        self._waiting: list[tuple[int, int, Callable[[int], None]]] = []
        self._seq = itertools.count()
        self.on_grant: Callable[[], None] | None = None   # the app's wake-up
        self.grants = 0

    def grant(self, until_us: int, now_us: int, reached: Callable[[int], None]) -> bool:
        """Allow sim time up to ``until_us``; ``reached(t_us)`` is called once sim time
        is there (t_us >= until_us, on the step grid). Returns True, without calling
        ``reached``, when it is there already (a barrier: the caller answers at once)."""
        self.grants += 1
        if until_us <= now_us:
            return True
        if until_us > self.horizon_us:
            self.horizon_us = until_us
        heapq.heappush(self._waiting, (until_us, next(self._seq), reached))
        if self.on_grant is not None:
            self.on_grant()
        return False

    def arrived(self, now_us: int) -> None:
        """Sim time is ``now_us`` and everything due there is sent: answer the grants."""
        w = self._waiting
        while w and w[0][0] <= now_us:
            _, _, reached = heapq.heappop(w)
            reached(now_us)

    def limit(self, target_us: int) -> int:
        """``target_us`` capped at the horizon."""
        return target_us if target_us <= self.horizon_us else self.horizon_us
