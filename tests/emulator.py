"""Start the real emulator as a child process for integration tests, and always stop it.

Instance numbers (ports, sysid) are allotted per test area so parallel runs never collide
(instance 10 is avoided: its API port 14540+10 is the GCS port 14550):
    mavlink 1-9, app 11-17, scenario 18-27, failsafe 28-36, spare 37-39.
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Iterator

from sitl.client.link import api_port as _api_port, vehicle_ports

REPO = Path(__file__).resolve().parent.parent


def api_port(instance: int) -> int:
    """UDP port on 127.0.0.1 the vehicle's API link sends to (MAVSDK / pymavlink listen here)."""
    return _api_port(instance)


def vehicle_api_port(instance: int) -> int:
    """Local UDP port of the vehicle's API link."""
    return vehicle_ports(instance)[0]


@contextlib.contextmanager
def emulator(instance: int, *args: str, speed: str = "10", zenoh: bool = False,
             log_dir: str | None = None, env: dict | None = None) -> Iterator[subprocess.Popen]:
    """Run ``python -m sitl run --instance N --speed X ...``; stop it (SIGTERM, then SIGKILL)
    on exit. stdout/stderr go to files in the log dir so a failing test can show them."""
    tmp = tempfile.mkdtemp(prefix=f"sitl-test-{instance}-")
    log_dir = log_dir or tmp
    cmd = [sys.executable, "-m", "sitl", "run", "--instance", str(instance), "--speed", speed,
           "--log-dir", log_dir]
    if not zenoh:
        cmd.append("--no-zenoh")
    cmd += list(args)
    if "--state-dir" not in args:  # saved parameters must not leak between test runs
        cmd += ["--state-dir", str(Path(tmp) / "state")]
    out = open(Path(tmp) / "stdout.txt", "wb")
    err = open(Path(tmp) / "stderr.txt", "wb")
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=out, stderr=err,
                            env={**os.environ, **(env or {})})
    proc.log_tmp = tmp  # type: ignore[attr-defined]
    try:
        yield proc
    finally:
        stop(proc, 5)
        out.close()
        err.close()


def stop(proc: subprocess.Popen, grace_s: float) -> None:
    """SIGTERM (the emulator's clean stop), then SIGKILL after ``grace_s`` [s wall]."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def output(proc: subprocess.Popen) -> str:
    """The child's stderr so far (for assertion messages)."""
    try:
        return (Path(proc.log_tmp) / "stderr.txt").read_text(errors="replace")[-4000:]
    except OSError:
        return ""
