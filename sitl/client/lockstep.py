"""The client side of lockstep (`sitl run --lockstep`, sitl/lockstep.py): a `Link` grants
the vehicle's sim time while it waits and sends only while the vehicle is paused."""
from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import common as mavlink

from sitl.lockstep import MAV_CMD_SIM_GRANT

STALL_S = 30.0   # [s wall] a grant not answered for this long: the vehicle is gone
#: [s wall] a grant not answered for this long is sent again (the command protocol's
#: retry): its answer can be lost when a long grant's telemetry overflows our socket, and
#: a grant already reached is answered at once with the present
RESEND_S = 1.0


class LockstepClient:
    """Mixed into `sitl.client.link.Link` (its ``conn``, ``sysid``, ``pump``, ``alive``,
    ``t_ms``; state set up by its constructor)."""

    link_error: type[Exception] = RuntimeError   # the Link's LinkError

    # ---- lockstep (sitl run --lockstep; sitl/lockstep.py) -----------------------------
    def enable_lockstep(self, step_s: float = 0.02) -> None:
        """Drive an emulator started with ``--lockstep``: from now on its sim time advances
        only while this client waits (`wait`), in grants of ``step_s`` [s sim] (or up to
        ``lockstep_stop()``, when that is sooner), and everything this client sends goes
        out while the vehicle is paused, after a barrier has brought every answer to what
        was sent before. So each action takes effect at an exact sim time, the same in
        every run and at every --speed."""
        if self.lockstep_ms is None:
            self._send_raw = self.conn.mav.send
            self.conn.mav.send = self._send_paused
        self.lockstep_ms = max(1, int(round(step_s * 1000)))

    def _send_paused(self, mavmsg, force_mavlink1: bool = False) -> None:
        self._settle()
        self._dirty = True
        self._send_raw(mavmsg, force_mavlink1=force_mavlink1)

    def _grant(self, until_ms: int) -> None:
        self._pending_ms = until_ms
        self._send_raw(self.conn.mav.command_long_encode(
            self.sysid, 1, MAV_CMD_SIM_GRANT, 0, float(until_ms), 0, 0, 0, 0, 0, 0))

    def _grant_ack(self, m) -> None:
        if m.result != mavlink.MAV_RESULT_ACCEPTED:
            if m.result != mavlink.MAV_RESULT_IN_PROGRESS:
                self._pending_ms = None
                raise self.link_error(f"lockstep grant refused (COMMAND_ACK result "
                                      f"{m.result}): is the emulator running with --lockstep?")
            return
        t = int(m.result_param2)
        if t > self.horizon_ms:
            self.horizon_ms = t
        if t > self.t_ms:
            self.t_ms = t
        if self._pending_ms is not None and t >= self._pending_ms:
            self._pending_ms = None

    def _settle(self, stall_s: float = STALL_S) -> None:
        """Pump until the outstanding grant (if any) is answered: the vehicle is paused
        and every message up to the horizon is in."""
        w_end = time.monotonic() + stall_s
        resend = time.monotonic() + RESEND_S
        while self._pending_ms is not None:
            self.pump(0.02)
            now = time.monotonic()
            if self._pending_ms is not None and now > resend:
                resend = now + RESEND_S
                self._grant(self._pending_ms)
            if now > w_end:
                self._pending_ms = None
                raise self.link_error(f"lockstep: no answer to the grant for {stall_s:.0f} s")
            if not self.alive():
                raise self.link_error("the emulator process exited")

    def _lockstep_advance(self, end_s: float | None) -> None:
        """One lockstep step of `wait`: a barrier if anything was sent since the last one,
        else a grant of one step (not past ``end_s`` [s sim] nor ``lockstep_stop()``)."""
        self._settle()
        if self._dirty:
            self._dirty = False
            self._grant(self.horizon_ms)
        else:
            until = self.horizon_ms + self.lockstep_ms
            for stop_s in (end_s, self.lockstep_stop() if self.lockstep_stop else None):
                if stop_s is not None:
                    stop_ms = math.ceil(stop_s * 1000.0 - 1e-6)
                    if self.horizon_ms < stop_ms < until:
                        until = stop_ms
            self._grant(until)
        self._settle()

