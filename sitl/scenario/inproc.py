"""`sitl run --lockstep` inside the campaign worker: the same `sitl.app.App`, built from the
same argv, on an asyncio loop of the worker's own thread, so a run starts no process and
imports nothing (``sitl campaign --launcher inprocess``).

The loop runs only while the run's client waits for the vehicle: the client's blocking
wait (`sitl.client.link.Link.wait_readable`) runs the loop until the client's socket has a
datagram, the wait's timeout passes or the app ends. In lockstep the vehicle moves only
on the client's grants anyway, so the flight, the logs and every message are those of a
``sitl run --lockstep`` child (tests/test_campaign_inproc.py compares the truth CSVs byte
for byte); what goes away is the process, its start-up and the two processes' hand-offs.
Measured (issue 17, a loaded 2-core machine): the same CPU per run as the forked child,
but a longer wall time, as the client no longer parses telemetry while the vehicle
computes the rest of a grant; so `fork` stays the default.

Popen-like (`poll`, `wait`, `send_signal`, `kill`, `returncode`, `cpu_time`), as
`sitl.scenario.launch.ForkedEmulator`, so the runner stops it the same way. Only for
single-threaded callers that use one client at a time (campaign pool workers).
"""
from __future__ import annotations

import asyncio
import contextlib
import logging
import select
import signal
import time
import traceback
from pathlib import Path


class InProcessEmulator:
    """``argv``: the ``sitl run ...`` arguments (``--lockstep`` required); its messages
    (the app's warnings, the MAVLink node's errors) go to ``stderr`` as a child's would."""

    def __init__(self, argv: list[str], stdout: Path, stderr: Path):
        from sitl.run import Parser, add_run_parser, check_run_args

        Path(stdout).write_bytes(b"")
        self._err = open(stderr, "w", buffering=1)
        self.returncode: int | None = None
        self.cpu_time = 0.0        # [s] CPU spent running the loop (the emulator's share)
        self.app = None
        self.loop = asyncio.new_event_loop()
        self._log = logging.StreamHandler(self._err)
        self._logger = logging.getLogger("sitl")
        self._logger.addHandler(self._log)
        self._propagate, self._logger.propagate = self._logger.propagate, False
        self._stop: asyncio.Event | None = None
        self.task = None
        c0 = time.process_time()
        try:
            ap = Parser(prog="sitl")
            add_run_parser(ap.add_subparsers(dest="command", metavar="COMMAND", required=True))
            args = ap.parse_args(argv)
            if not args.lockstep:
                raise ValueError("the in-process emulator runs only with --lockstep")
            with contextlib.redirect_stderr(self._err):
                cfg, err = check_run_args(args)
            if err:
                raise ValueError(err)
            self.task = self.loop.create_task(self._main(args, cfg))
        except BaseException as e:  # noqa: BLE001 - reported as a child's exit would be
            self._fail(e, 2)
        finally:
            self.cpu_time += time.process_time() - c0

    async def _main(self, args, cfg) -> None:
        from sitl.app import App
        from sitl.clock import make_clock

        self._stop = asyncio.Event()
        self.app = app = App(cfg, make_clock(args.speed, args.count), instance=args.instance,
                             count=args.count, seed=args.seed,
                             log_dir=None if args.no_log else args.log_dir, zenoh=False,
                             state_dir=args.state_dir, out=self._err, lockstep=True)
        try:
            await app.start()
            reason = await app.run(self._stop)
        finally:
            await app.aclose()
        print(f"sitl: {reason}: {app.sim_s:.3f} s sim in {app.wall_s:.3f} s wall (in-process)"
              + (f"; logs in {app.run_dir}" if app.run_dir else ""), file=self._err)

    def _fail(self, e: BaseException, code: int) -> None:
        self._err.write("".join(traceback.format_exception(e)))
        self._finish(code)

    def _finish(self, code: int) -> None:
        if self.returncode is not None:
            return
        self.returncode = code
        try:   # let the closed transports release their sockets, as asyncio.run does
            self.loop.run_until_complete(self.loop.shutdown_asyncgens())
            self.loop.run_until_complete(asyncio.sleep(0))
        finally:
            self.loop.close()
            self._logger.removeHandler(self._log)
            self._logger.propagate = self._propagate
            self._err.close()

    def _reap(self) -> None:
        if self.returncode is None and self.task is not None and self.task.done():
            e = None if self.task.cancelled() else self.task.exception()
            if e is not None:
                self._fail(e, 1)
            else:
                self._finish(0)

    # --- the client's wait (Link.wait_readable) ---------------------------------------
    def wait_readable(self, sock, wait_s: float) -> bool:
        """Run the emulator until ``sock`` is readable, ``wait_s`` [s wall] pass or it
        ends; True when ``sock`` is readable."""
        self._reap()
        if self.returncode is not None:
            return bool(select.select([sock], [], [], wait_s)[0])
        self._run(wait_s, sock.fileno())
        return bool(select.select([sock], [], [], 0)[0])

    def _run(self, wait_s: float | None, fd: int | None = None) -> None:
        loop = self.loop
        fut = loop.create_future()

        def done(*_):
            if not fut.done():
                fut.set_result(None)
        if fd is not None:
            loop.add_reader(fd, done)
        h = loop.call_later(wait_s, done) if wait_s is not None else None
        self.task.add_done_callback(done)
        c0 = time.process_time()
        try:
            loop.run_until_complete(fut)
        finally:
            self.cpu_time += time.process_time() - c0
            if fd is not None:
                loop.remove_reader(fd)
            if h is not None:
                h.cancel()
            self.task.remove_done_callback(done)
        self._reap()

    # --- Popen-like ---------------------------------------------------------------------
    def poll(self) -> int | None:
        self._reap()
        return self.returncode

    def send_signal(self, sig: int) -> None:
        """SIGTERM/SIGINT: stop as ``sitl run`` does (logs flushed); SIGKILL: `kill`."""
        if self.poll() is not None:
            return
        if sig == signal.SIGKILL:
            self.kill()
            return
        if self._stop is not None:
            self._stop.set()
        gate = self.app.lockstep if self.app is not None else None
        if gate is not None and gate.on_grant is not None:
            gate.on_grant()   # wake the paused app so it sees the stop at once

    def wait(self, timeout: float | None = None) -> int:
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            left = None if end is None else end - time.monotonic()
            if left is not None and left <= 0:
                import subprocess
                raise subprocess.TimeoutExpired(["sitl", "run", "(in-process)"], timeout)
            self._run(left)
        return self.returncode

    def kill(self) -> None:
        if self.poll() is None:
            self.task.cancel()
            with contextlib.suppress(BaseException):
                self._run(5.0)
            if self.app is not None:
                self.app.close()
            self._finish(-signal.SIGKILL)
