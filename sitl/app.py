"""The emulator process: N vehicles, their MAVLink nodes, Zenoh and logs, on one asyncio loop.

One loop iteration (a *chunk*, see `sitl.clock`):
    target = clock.next_target(t)
    every vehicle: run_until(target), stopping at the exact sim instants where a log or Zenoh
        sample is due and where a timed input (`App.at`) applies
    every MAVLink node: poll() (streams due in sim time, STATUSTEXT); Zenoh status/faults
    await clock.wait(target)  (deadline at real time, a bare yield at --speed max)
Datagrams are handled by the nodes' asyncio protocols between chunks, so a chunk must stay
short (a few ms of CPU) for COMMAND_ACKs to go out promptly.
"""
from __future__ import annotations

import asyncio
import heapq
import itertools
import os
import sys
import time
from pathlib import Path
from typing import Callable

from sitl.clock import Clock
from sitl.config import Config

from sitl.slots import ROW_LEN, Slot, new_run_dir, placement  # noqa: F401 (re-exported)


class App:
    """Build with a validated `Config`; ``await run()``; ``close()`` (also on errors).

    instance   first instance number (ports and sysid, PX4-style); vehicles get
               instances ``instance .. instance + count - 1`` and sysid ``1 + that``.
    log_dir    None: no logs; else each run writes to a new folder below it.
    zenoh      publish telemetry on Zenoh (peer on tcp/127.0.0.1:7447+instance).
    mavlink    False only for in-process tests and benchmarks without sockets.
    state_dir  saved parameters: None = none (in-process default); the CLI passes a dir.
    wipe_params  delete the saved parameters first; signing_key  32-byte MAVLink 2 secret.
    log_max_mb   cap of this run's logs [MB] (None: the config's log.max_mb; 0: none).
    web_port   serve the fault console (sitl.web, needs MAVLink) on 127.0.0.1:web_port;
               its URL with the access token is ``web.url`` after `start`.
    lockstep   sim time advances only as far as clients grant (`sitl.lockstep`).
    """

    def __init__(self, cfg: Config, clock: Clock, *, instance: int = 0, count: int = 1,
                 seed: int = 0, log_dir: str | Path | None = None, zenoh: bool = False,
                 zenoh_config: str | None = None, mavlink: bool = True, out=sys.stderr,
                 state_dir: str | Path | None = None, wipe_params: bool = False,
                 signing_key: bytes | None = None, log_max_mb: float | None = None,
                 web_port: int | None = None, lockstep: bool = False):
        from sitl import persist

        self.cfg, self.clock, self.instance, self.count = cfg, clock, instance, count
        self.out = out
        self._inputs: list[tuple[int, int, Callable[[], None]]] = []
        self._seq = itertools.count()
        self.slots: list[Slot] = []
        self.run_dir: Path | None = None
        self.bridge = None
        self.logs = None   # sitl.telemetry.logfile.LogSet: the run's logs (flush, cap, errors)
        self.web = None
        self.stop_reason = ""
        self.wall_s = 0.0
        self.sim_s = 0.0
        self.chunks = 0
        self._closed = False
        self._started = False
        self._lag_warned = -1e9
        self._locks: list[int] = []
        self._signing: list = []   # sitl.signing_state.SigningStore per signed vehicle
        socks: list = []   # per vehicle: its bound MAVLink sockets, until its node owns them
        self.lockstep = None
        self._granted: asyncio.Event | None = None
        if lockstep:
            from sitl.lockstep import Lockstep
            self.lockstep = Lockstep()
        try:
            # Nothing on disk is touched before every port is bound (a second launch that
            # fails must not wipe or rewrite the first one's state); the lock comes first.
            if state_dir is not None:
                for k in range(count):
                    self._locks.append(persist.lock_instance(instance + k, state_dir))
            if zenoh:
                self._open_zenoh(zenoh_config)
            if mavlink:
                from sitl.mavlink.links import bind_links
                for k in range(count):
                    socks.append(bind_links(cfg, instance + k))
            # saved values go in before the vehicles are built
            prepared = persist.prepare_fleet(cfg, instance, count, state_dir, wipe_params,
                                             self._warn)
            seq0 = [0] * count   # the boot HEARTBEATs: a signed vehicle signs all it sends
            if socks and signing_key is None:
                from sitl.mavlink import boot
                seq0 = [boot.announce(sk, vc, instance + k)
                        for k, ((vc, _, _), sk) in enumerate(zip(prepared, socks))]
            from sitl.vehicle import Vehicle  # deferred: `sitl --help` stays light
            for k, (vcfg, saved, ppath) in enumerate(prepared):
                v = Vehicle(vcfg, instance=instance + k, seed=seed + k,
                            offset_ne=placement(k, cfg["fleet.spacing"]))
                self.slots.append(Slot(v))
                if ppath is not None:
                    self.slots[-1].persist = persist.ParamPersist(v.params, ppath, self._warn)
                    self.slots[-1].persist.attach(saved)
            self._speed_sync = False
            for s in self.slots:   # SIM_SPEED: the speed in use; a change sets the clock
                s.vehicle.params.set("SIM_SPEED", clock.speed or 0.0)
                s.vehicle.params.subscribe(self._on_param)
            if mavlink:
                from sitl.mavlink.node import MavlinkNode  # pymavlink only if used
                for s, sk, seq in zip(self.slots, socks, seq0):
                    s.node = MavlinkNode(s.vehicle, cfg, s.vehicle.instance,
                                         signing_key=signing_key, sockets=sk,
                                         lockstep=self.lockstep, first_seq=seq)
                    if s.persist is not None:  # PARAM_SET echoes wait for the save
                        s.node.save_params = s.persist.save_now
                    s.node.shell.clock_describe = clock.describe
                    s.node.streams.on_rates = self._fit_chunks
                    if s.persist is not None and s.node.signing is not None:
                        self._signing.append(self._signing_store(s))
                socks = []
                self._fit_chunks()
            if log_dir is not None:
                self._open_logs(log_dir, log_max_mb)
            if self.bridge is not None:
                self._add_zenoh_vehicles()
            if web_port is not None:
                if not mavlink:
                    raise ValueError("the web console needs the MAVLink nodes (mavlink=True)")
                from sitl.web.server import ConsoleServer  # deferred: aiohttp only if used
                self.web = ConsoleServer([(s.vehicle, s.node) for s in self.slots],
                                         clock.speed, web_port, cfg["web.rate_hz"])
        except BaseException:
            for sk in socks:
                for sock in sk:
                    sock.close()
            self.close()
            raise

    # --- set-up ---------------------------------------------------------------------
    def _warn(self, line: str) -> None:
        print(line, file=self.out, flush=True)

    def _open_logs(self, log_dir, max_mb: float | None) -> None:
        from sitl.telemetry.flightlog import EventCsv, TruthCsv
        from sitl.telemetry.logfile import LogSet
        from sitl.telemetry.tlog import TlogWriter
        from sitl.telemetry.ulog_logger import BASE_HZ as ULOG_HZ, FlightUlog

        self.run_dir = new_run_dir(log_dir, self.instance)
        epoch0_us = int(time.time() * 1e6)
        rate = self.cfg["log.csv_rate_hz"]
        mb = self.cfg["log.max_mb"] if max_mb is None else max_mb
        self.logs = logs = LogSet(int(mb * 1e6), self._log_problem)
        for s in self.slots:
            name = f"sysid{s.vehicle.sysid}"
            csvlog = TruthCsv(self.run_dir / f"{name}.csv", s.vehicle, logs)
            s.add_sampler(rate, csvlog.sample)
            ev = EventCsv(self.run_dir / f"{name}-events.csv", logs)
            s.vehicle.subscribe(ev)
            if s.node is not None and self.cfg["log.tlog"]:
                tl = TlogWriter(self.run_dir / f"{name}.tlog", epoch0_us, logs)
                s.node.add_tap(tl.write)
            if int(s.vehicle.params["SDLOG_MODE"]) >= 0:   # issue 12: ULog per flight
                ul = FlightUlog(self.run_dir, s.vehicle, epoch0_us, logs)
                s.closers.append(ul)
                s.add_sampler(ULOG_HZ, ul.sample)
                if s.node is not None:
                    s.node.add_tap(ul.frame, received_only=True)
                    s.node.logs.source = ul

    def _signing_store(self, s: Slot):
        """The saved signing stamps of ``s`` (restored now: no replay across restarts)."""
        from sitl.signing_state import FILE_NAME, SigningStore
        store = SigningStore(s.node.signing, s.persist.path.parent / FILE_NAME, self._warn)
        store.load()
        s.node.signing.refresh(s.node.enc.mav)
        return store

    def _log_problem(self, line: str) -> None:
        """A log stopped (write error, cap): one line on stderr and as STATUSTEXT."""
        from sitl.api import Severity
        self._warn(line)
        for s in self.slots:
            if s.node is not None and s.node.started:
                s.node.statustext(Severity.WARNING, line.removeprefix("sitl: "))

    def _open_zenoh(self, zenoh_config: str | None) -> None:
        from sitl.telemetry.zenoh_bridge import ZenohBridge

        self.bridge = ZenohBridge(self.instance, zenoh_config)

    def _add_zenoh_vehicles(self) -> None:
        status_us = int(round(1e6 / self.cfg["zenoh.status_rate_hz"]))
        for s in self.slots:
            s.zpub = self.bridge.add_vehicle(s.vehicle, status_us)
            s.add_sampler(self.cfg["zenoh.pose_rate_hz"], s.zpub.pose)
            s.add_sampler(self.cfg["zenoh.motors_rate_hz"], s.zpub.motors)

    def _fit_chunks(self) -> None:
        """Chunks no longer than the fastest stream of any link (`sitl.clock.Clock.fit`)."""
        self.clock.fit(min((s.node.streams.fastest_us() for s in self.slots
                            if s.node is not None), default=1 << 62))

    # --- timed inputs ---------------------------------------------------------------
    def at(self, t_us: int, fn: Callable[[], None]) -> None:
        """Call ``fn()`` when every vehicle has reached sim time ``t_us`` exactly (before
        the ticks after it): inputs on a sim-time schedule, independent of the clock."""
        heapq.heappush(self._inputs, (int(t_us), next(self._seq), fn))

    @property
    def t_us(self) -> int:
        return self.slots[0].vehicle.t_us

    def _advance(self, target: int) -> None:
        inputs = self._inputs
        while inputs and inputs[0][0] <= target:
            t_in, _, fn = heapq.heappop(inputs)
            for s in self.slots:
                s.run_to(t_in)
            fn()
        for s in self.slots:
            s.run_to(target)

    # --- the loop -------------------------------------------------------------------
    async def start(self) -> None:
        """Bind the MAVLink sockets (first HEARTBEAT goes out) and anchor the clock."""
        if self._started:
            return
        self._started = True
        for s in self.slots:
            if s.node is not None:
                await s.node.start()
        for s in self.slots:
            if s.zpub is not None:
                s.zpub.poll()
        if self.web is not None:
            await self.web.start()
        if self.lockstep is not None and self.bridge is not None:
            from sitl.telemetry.zenoh_lockstep import ZenohLockstep
            loop = asyncio.get_running_loop()
            for s in self.slots:
                zl = ZenohLockstep(self.bridge.session, s.vehicle.sysid, self.lockstep,
                                   lambda: self.t_us, loop)
                s.closers.insert(0, zl)
        self.clock.start(self.t_us, self.slots[0].vehicle.dt_us)

    async def run(self, stop: asyncio.Event | None = None, until_us: int | None = None) -> str:
        """Run until ``stop`` is set or sim time reaches ``until_us``; returns the reason."""
        await self.start()
        slots = self.slots
        w0 = time.perf_counter()
        t0 = self.t_us
        # lockstep: a stop (SIGTERM) wakes the pause at once, not at its next 0.1 s look
        waker = asyncio.ensure_future(self._wake_on(stop)) \
            if stop is not None and self.lockstep is not None else None
        try:
            while True:
                if stop is not None and stop.is_set():
                    self.stop_reason = "stopped"
                    break
                target = self.clock.next_target(self.t_us)
                # a chunk also ends where telemetry is due, so every message samples the
                # vehicle at its own instant whatever the chunks (speed): a 20 Hz stream
                # is not on the 4 ms step grid of every chunk size
                for s in slots:
                    if s.node is not None and self.t_us < s.node.streams.next_due < target:
                        target = s.node.streams.next_due
                if until_us is not None and target >= until_us:
                    target = until_us
                if self.lockstep is not None:
                    target = self.lockstep.limit(target)
                    if target <= self.t_us:   # paused at the horizon: wait for a grant
                        await self._pause(stop)
                        continue
                self._advance(target)
                for s in slots:
                    if s.node is not None:
                        s.node.poll()
                    if s.zpub is not None:
                        s.zpub.poll()
                    if s.persist is not None:
                        s.persist.flush()
                if self.logs is not None:
                    self.logs.poll()
                if self.lockstep is not None:
                    self.lockstep.arrived(self.t_us)   # after the telemetry due there
                self.chunks += 1
                if not self.chunks & 255:
                    self._check_lag()
                    for st in self._signing:
                        st.poll()
                if until_us is not None and self.t_us >= until_us:
                    self.stop_reason = "duration reached"
                    break
                await self.clock.wait(target)
        finally:
            if waker is not None:
                waker.cancel()
            self.wall_s = time.perf_counter() - w0
            self.sim_s = (self.t_us - t0) / 1e6
        return self.stop_reason

    async def _wake_on(self, stop: asyncio.Event) -> None:
        await stop.wait()
        if self._granted is not None:
            self._granted.set()

    def _on_param(self, name: str, value) -> None:
        if name == "SIM_SPEED" and not self._speed_sync:
            self.set_speed(None if value == 0 else float(value))

    def set_speed(self, speed: float | None) -> None:
        """Change the speed factor now (None: as fast as possible). Sim time goes on from
        where it is; the new clock's pacing starts from this instant (no catch-up, no
        wait), so the trajectory is the one of any other speed. Every vehicle's SIM_SPEED
        shows it."""
        from sitl.clock import make_clock
        clock = make_clock(speed, len(self.slots))
        self.clock = clock
        self._fit_chunks()
        if self._started:
            clock.start(self.t_us, self.slots[0].vehicle.dt_us)
        self._speed_sync = True
        try:
            for s in self.slots:
                s.vehicle.params.set("SIM_SPEED", speed or 0.0)
        finally:
            self._speed_sync = False

    async def _pause(self, stop: asyncio.Event | None) -> None:
        """Lockstep, at the horizon: answer the grants reached, serve the links until a
        grant (or ``stop``) comes, then re-anchor the pacing (no catch-up burst)."""
        ls = self.lockstep
        ls.arrived(self.t_us)
        if self._granted is None:
            self._granted = asyncio.Event()
            ls.on_grant = self._granted.set
        while ls.horizon_us <= self.t_us and not (stop is not None and stop.is_set()):
            self._granted.clear()
            for s in self.slots:
                if s.node is not None:
                    s.node.poll()
            try:
                await asyncio.wait_for(self._granted.wait(), 0.1)
            except asyncio.TimeoutError:
                pass
        self.clock.start(self.t_us, self.slots[0].vehicle.dt_us)

    def _check_lag(self) -> None:
        """Say so (at most every 10 s) when real-time pacing is over 1 s behind: the CPU
        cannot keep this many vehicles at this speed; sim time then runs slower."""
        lag = self.clock.lag_s(self.t_us)
        now = time.monotonic()
        if lag > 1.0 and now - self._lag_warned >= 10.0:
            self._lag_warned = now
            self._warn(f"sitl: warning: {lag:.1f} s behind {self.clock.describe()} "
                       f"({len(self.slots)} vehicle(s)): the CPU cannot keep up")

    def run_sync(self, until_us: int | None = None) -> str:
        """Run on a fresh event loop until ``until_us`` [us sim], then `close` (on that loop:
        the UDP transports need it). For in-process use (tests, benchmarks)."""
        async def main() -> str:
            try:
                return await self.run(until_us=until_us)
            finally:
                await self.aclose()
        return asyncio.run(main())

    async def aclose(self) -> None:
        """`close`, after the console's connections are closed (they need the loop)."""
        if self.web is not None and not self._closed:
            await self.web.close()
        self.close()

    def close(self) -> None:
        """Free ports, flush and close logs, save parameters, close Zenoh. Idempotent. Each
        part closes on its own: one failing (a full disk ...) is reported in one line and
        the others still close. Call it on the event loop that ran the app."""
        if self._closed:
            return
        self._closed = True
        parts: list[tuple[str, Callable[[], object]]] = []
        for s in self.slots:
            if s.node is not None:
                parts.append(("MAVLink node", s.node.close))
            parts += [("log", c.close) for c in s.closers]
        if self.logs is not None:
            parts.append(("logs", self.logs.close))
        parts += [("saved parameters", s.persist.close) for s in self.slots
                  if s.persist is not None]
        parts += [("saved signing state", st.close) for st in self._signing]
        if self.bridge is not None:
            parts.append(("Zenoh", self.bridge.close))
        parts += [("state lock", lambda fd=fd: os.close(fd)) for fd in self._locks]
        for what, fn in parts:
            try:
                fn()
            except Exception as e:  # keep closing the rest
                self._warn(f"sitl: closing {what}: {type(e).__name__}: {e}")
