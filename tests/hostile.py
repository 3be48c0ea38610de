"""Helpers of the hostile-user tests (issue 15): the real emulator in a private mount
namespace with a tiny tmpfs (a full disk), strict parsers of the run logs (every record
whole), and a kill -9 of the emulator."""
from __future__ import annotations

import contextlib
import csv
import os
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

from tests.emulator import REPO, stop


def can_mount_tmpfs() -> bool:
    """True when ``unshare -m`` + a tmpfs mount works here (root or user namespaces)."""
    if shutil.which("unshare") is None:
        return False
    r = subprocess.run(["unshare", "-m", "sh", "-c",
                        "d=$(mktemp -d) && mount -t tmpfs -o size=64k tmpfs $d && umount $d; "
                        "r=$?; rmdir $d; exit $r"], capture_output=True)
    return r.returncode == 0


@contextlib.contextmanager
def run_emulator(instance: int, tmp: Path, *args: str, speed: str = "10",
                 small_fs_kb: int | None = None, mount: Path | None = None,
                 env: dict | None = None, zenoh: bool = False) -> Iterator[subprocess.Popen]:
    """``python -m sitl run --instance N ...`` with stderr in ``tmp/stderr.txt``; with
    ``small_fs_kb`` it runs in a private mount namespace where ``mount`` (a folder) is a
    tmpfs of that size (seen from outside only as ``/proc/<pid>/root/<mount>``). Always
    stopped at exit (SIGTERM, then SIGKILL)."""
    cmd = [sys.executable, "-m", "sitl", "run", "--instance", str(instance), "--speed", speed,
           *([] if zenoh else ["--no-zenoh"]), *args]
    if small_fs_kb is not None:
        mount.mkdir(parents=True, exist_ok=True)
        cmd = ["unshare", "-m", "sh", "-c",
               f'mount -t tmpfs -o size={int(small_fs_kb)}k tmpfs "$0" && exec "$@"',
               str(mount), *cmd]
    err = open(tmp / "stderr.txt", "wb")
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=err,
                            env={**os.environ, **(env or {})})
    proc.err_path = tmp / "stderr.txt"  # type: ignore[attr-defined]
    try:
        yield proc
    finally:
        stop(proc, 10)
        err.close()


def stderr_of(proc) -> str:
    return Path(proc.err_path).read_text(errors="replace")


def wait_for(pred, wall_s: float, what: str, pump=None) -> None:
    end = time.monotonic() + wall_s
    while not pred():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        if pump is not None:
            pump()
        else:
            time.sleep(0.02)


def tlog_records(path: Path) -> list[tuple[int, int]]:
    """Every record of a .tlog as (timestamp [us], message id); AssertionError unless the
    file is whole records only (8-byte timestamp + one complete MAVLink 1/2 frame)."""
    data = path.read_bytes()
    out, i = [], 0
    while i < len(data):
        assert i + 8 + 3 <= len(data), f"{path}: partial record at byte {i} of {len(data)}"
        (ts,) = struct.unpack_from(">Q", data, i)
        j = i + 8
        magic = data[j]
        if magic == 0xFD:
            n = 10 + data[j + 1] + 2 + (13 if data[j + 2] & 1 else 0)
            mid = data[j + 7] | data[j + 8] << 8 | data[j + 9] << 16
        elif magic == 0xFE:
            n = 6 + data[j + 1] + 2
            mid = data[j + 5]
        else:
            raise AssertionError(f"{path}: no frame start at byte {j}")
        assert j + n <= len(data), f"{path}: partial frame at byte {j} of {len(data)}"
        out.append((ts, mid))
        i = j + n
    return out


def csv_rows(path: Path, width: int | None = None) -> list[list[str]]:
    """Rows of a CSV that must end on a whole record (a newline) with ``width`` fields."""
    text = path.read_text()
    assert text.endswith("\n"), f"{path}: last record not whole: {text[-80:]!r}"
    rows = list(csv.reader(text.splitlines()))
    if width is not None:
        bad = [k for k, r in enumerate(rows) if len(r) != width]
        assert not bad, f"{path}: rows {bad[:5]} have not {width} fields"
    return rows
