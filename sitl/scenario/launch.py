"""Starting one emulator for a scenario run: a free instance number (a lock file per
instance, so parallel runs in any process never collide, and a check that its UDP ports
are free), the process itself (``python -m sitl run`` as a subprocess, or the same
`sitl.run.main` in a child forked from an already-imported worker: `ForkedEmulator`), and
stopping it.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Iterator

REPO = Path(__file__).resolve().parent.parent.parent
INSTANCE_POOL = tuple(range(18, 28))
LOCK_DIR = Path(tempfile.gettempdir()) / "sitl-instance-locks"


@contextlib.contextmanager
def claim_instance(pool=INSTANCE_POOL, wait: float = 600.0) -> Iterator[int]:
    """Hold an exclusive lock on a free instance number of ``pool`` for the block."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    while True:
        for n in pool:
            f = open(LOCK_DIR / f"{n}.lock", "w")
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.close()
                continue
            if not ports_free(n):  # taken by something that does not use these locks
                fcntl.flock(f, fcntl.LOCK_UN)
                f.close()
                continue
            try:
                yield n
            finally:
                fcntl.flock(f, fcntl.LOCK_UN)
                f.close()
            return
        if time.monotonic() - t0 > wait:
            raise RuntimeError(f"no free instance in {pool[0]}-{pool[-1]}")
        time.sleep(0.1)


def ports_free(n: int) -> bool:
    """The UDP ports instance ``n`` needs (ours 14540+n; the vehicle's 14580+n, 18570+n)."""
    import socket

    from sitl.client.link import api_port, vehicle_ports
    for port in (api_port(n), *vehicle_ports(n)):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        finally:
            s.close()
    return True


class ForkedEmulator:
    """``sitl run`` in a child forked from this (already-imported) process: the same
    ``sitl.run.main(argv)`` as ``python -m sitl run``, without interpreter start-up and
    imports (~0.2 s a run, see tools/bench_campaign.py). Popen-like: poll, wait,
    send_signal, kill, returncode. Only for single-threaded callers (campaign workers)."""

    def __init__(self, argv: list[str], stdout: Path, stderr: Path, close_fds=()):
        out_fd = os.open(stdout, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        err_fd = os.open(stderr, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        sys.stdout.flush(); sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # child: never returns
            code = 1
            try:
                os.dup2(out_fd, 1); os.dup2(err_fd, 2)
                for fd in (out_fd, err_fd, *close_fds):
                    os.close(fd)
                os.chdir(REPO)
                signal.signal(signal.SIGINT, signal.default_int_handler)
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                from sitl.scenario.executors import set_pdeathsig
                set_pdeathsig()  # never outlive the run that owns us
                from sitl.run import main
                code = main(argv)
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else 1
            except BaseException:  # noqa: BLE001 - report, then leave without cleanup
                import traceback
                traceback.print_exc()
            finally:
                try:
                    sys.stdout.flush(); sys.stderr.flush()
                finally:
                    os._exit(code or 0)
        os.close(out_fd); os.close(err_fd)
        self.pid = pid
        self.returncode: int | None = None
        self.cpu_time: float | None = None  # [s] user+sys of the emulator, once it exited

    def poll(self) -> int | None:
        if self.returncode is None:
            pid, status, ru = os.wait4(self.pid, os.WNOHANG)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
                self.cpu_time = ru.ru_utime + ru.ru_stime
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        t_end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if t_end is not None and time.monotonic() > t_end:
                raise subprocess.TimeoutExpired(["sitl", "run"], timeout)
            time.sleep(0.005)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def preload(emulator: bool, scenario=None) -> None:
    """Import what a run needs before the workers fork (they inherit it). ``emulator``:
    also what `sitl run` imports, so a forked emulator starts without importing, and,
    with a ``scenario`` (`sitl.scenario.schema.Scenario`), its vehicle's model built once:
    the model's generated code is cached by its equations, so no run compiles it again."""
    import importlib
    for mod in ("sitl.scenario.runner", "sitl.scenario.timeline") + (
            ("sitl.run", "sitl.app", "sitl.vehicle", "sitl.mavlink.node",
             "sitl.telemetry.flightlog", "sitl.telemetry.tlog", "asyncio") if emulator else ()):
        try:
            importlib.import_module(mod)
        except ImportError:
            pass
    if emulator and scenario is not None:
        try:
            from sitl.config import load_config
            from sitl.model.plant import plant_from_config
            plant_from_config(load_config(scenario.config_path, scenario.overrides))
        except Exception:  # noqa: BLE001 - only a head start: each run builds its own anyway
            pass


def spawn_emulator(argv: list[str], stdout, stderr) -> subprocess.Popen:
    """``python -m sitl run ...`` as a child process; it gets SIGTERM if this process dies
    (a killed `sitl test` leaves no emulator behind)."""
    return subprocess.Popen([sys.executable, "-m", "sitl", *argv], cwd=REPO, stdout=stdout,
                            stderr=stderr, env={**os.environ, "PYTHONUNBUFFERED": "1"},
                            preexec_fn=_pdeathsig_fn())


def _pdeathsig_fn():
    """A preexec_fn asking for SIGTERM when the parent dies (Linux), or None. prctl is
    looked up here, in the parent: the child between fork and exec must not import (a
    Dask worker has threads, and one may hold the import lock at the fork)."""
    if sys.platform != "linux":
        return None
    try:
        import ctypes
        prctl = ctypes.CDLL(None).prctl
    except (OSError, AttributeError):
        return None
    return lambda: prctl(1, int(signal.SIGTERM))   # PR_SET_PDEATHSIG


def stop_emulator(proc) -> None:
    """SIGTERM (the app flushes its logs on it), SIGKILL after 10 s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)  # the app flushes its logs on SIGTERM
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def child_cpu(proc) -> float | None:
    """CPU seconds the stopped emulator used (fork: its wait4 rusage; spawn: /proc is gone
    once reaped, so read it from the Popen's rusage when available)."""
    if isinstance(proc, ForkedEmulator):
        return proc.cpu_time
    ru = getattr(proc, "rusage", None)
    return (ru.ru_utime + ru.ru_stime) if ru is not None else None
