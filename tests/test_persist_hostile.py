"""Saved state against hostile or unlucky use, with the real emulator (issue 15, defects
10, 7, 4, 9). Instances 153-156.

10  PARAM_SET 11, 12, 13.5 in a burst, kill -9 right after the last echo: the file and
    the restarted vehicle hold 13.5 (the echo waits for the save).
4   a second launch (--wipe-params) on a running instance, or with a port in use: one
    line, exit 1, nothing on disk touched; the state lock refuses at once.
9   SIGTERM during start-up: a clean stop.
"""
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from pymavlink.dialects.v20 import common as mav
from sitl.client import vehicle_ports
from tests.emulator import REPO
from tests.hostile import run_emulator, stderr_of
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(120)


def test_echo_means_saved_even_after_kill9(tmp_path):
    inst = 153
    state = tmp_path / "state"
    for rnd in range(3):
        with run_emulator(inst, tmp_path, "--state-dir", str(state), "--no-log",
                          speed="1") as proc:
            c = Client(inst)
            try:
                c.connect()
                if rnd:
                    assert c.get_param("GF_MAX_HOR_DIST") == 13.5 + rnd - 1, stderr_of(proc)
                vals = (11.0, 12.0, 13.5 + rnd)
                for v in vals:   # a burst: no wait between them
                    c.conn.mav.param_set_send(c.sysid, 1, b"GF_MAX_HOR_DIST", v,
                                              mav.MAV_PARAM_TYPE_REAL32)
                c.wait(lambda: c.params.get("GF_MAX_HOR_DIST") == vals[-1], 5.0,
                       "the last echo")
                os.kill(proc.pid, signal.SIGKILL)   # right after the echo
                proc.wait(10)
            finally:
                c.close()
        saved = json.loads((state / f"instance-{inst}" / "params.json").read_text())
        assert saved["params"]["GF_MAX_HOR_DIST"] == vals[-1]


def _saved(state, inst):
    return json.loads((state / f"instance-{inst}" / "params.json").read_text())["params"]


def _sitl(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "sitl", "run", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def test_second_launch_touches_nothing_and_refuses_at_once(tmp_path):
    """4: --wipe-params on a running instance: one line, exit 1, the first one's saved
    parameters intact; the lock refuses a second process on the same state at once."""
    inst = 154
    state = tmp_path / "state"
    with run_emulator(inst, tmp_path, "--state-dir", str(state), "--no-log") as proc:
        c = Client(inst)
        try:
            c.connect()
            c.set_param("GF_MAX_HOR_DIST", 222.0)
            assert _saved(state, inst) == {"GF_MAX_HOR_DIST": 222.0}
            t0 = time.monotonic()
            p = _sitl("--instance", str(inst), "--no-zenoh", "--no-log", "--state-dir",
                      str(state), "--wipe-params", "--duration", "5")
            took = time.monotonic() - t0
            lines = p.stderr.strip().splitlines()
            assert p.returncode == 1 and len(lines) == 1, p.stderr
            assert "in use by another sitl run" in lines[0] and f"pid {proc.pid}" in lines[0]
            assert took < 10.0
            assert _saved(state, inst) == {"GF_MAX_HOR_DIST": 222.0}
            assert c.get_param("GF_MAX_HOR_DIST") == 222.0   # the first one flies on
        finally:
            c.close()


def test_ports_bound_before_the_state_is_touched(tmp_path):
    """4: a port in use (not by an emulator): --wipe-params fails with one line and the
    saved file is still there; so is a corrupt file (not set aside before the ports)."""
    inst = 155
    state = tmp_path / "state"
    d = state / f"instance-{inst}"
    d.mkdir(parents=True)
    (d / "params.json").write_text('{"format": 1, "params": {"GF_MAX_HOR_DIST": 99.0}}\n')
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", vehicle_ports(inst)[1]))   # the GCS link's port, bound last
    try:
        p = _sitl("--instance", str(inst), "--no-zenoh", "--state-dir", str(state),
                  "--wipe-params", "--log-dir", str(tmp_path / "logs"))
    finally:
        s.close()
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 1 and len(lines) == 1 and "in use" in lines[0], p.stderr
    assert _saved(state, inst) == {"GF_MAX_HOR_DIST": 99.0}
    assert not (tmp_path / "logs").exists() or not list((tmp_path / "logs").iterdir())


def test_sigterm_during_start_up_is_a_clean_stop(tmp_path):
    """9: SIGTERM in the first milliseconds of sitl's own code: exit 0, no traceback. The
    child runs with -X importtime, which reports each import as it completes: the signal
    goes 50 to 200 ms after the `sitl` package is imported (the handlers are installed
    right after it; before, only the event loop installed them, ~0.4 s later)."""
    inst = 156
    for delay in (0.05, 0.05, 0.1, 0.2):
        proc = subprocess.Popen([sys.executable, "-X", "importtime", "-m", "sitl", "run",
                                 "--instance", str(inst), "--no-zenoh", "--no-log",
                                 "--state-dir", str(tmp_path / "s")], cwd=REPO,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        lines: list[str] = []
        seen = threading.Event()

        def read():
            for line in proc.stderr:
                lines.append(line)
                if re.search(r"\| sitl$", line):
                    seen.set()
        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        assert seen.wait(30), "".join(lines[-20:])
        time.sleep(delay)
        proc.send_signal(signal.SIGTERM)
        proc.wait(30)
        reader.join(10)
        err = "".join(ln for ln in lines if not ln.startswith("import time:"))
        assert proc.returncode == 0, (delay, proc.returncode, err)
        assert "Traceback" not in err, err


DEEP = 200_000  # nesting levels: far beyond Python's recursion limit


@pytest.mark.parametrize("kind", ["nested", "nested-truncated", "fifo", "folder"])
def test_broken_state_file_is_set_aside_and_the_start_goes_on(tmp_path, kind):
    """7: params.json deeply nested (valid or truncated), a FIFO or a folder: one line,
    the file kept aside, start on defaults (and SIGTERM stops it: no hang)."""
    inst = 157
    state = tmp_path / "state"
    d = state / f"instance-{inst}"
    d.mkdir(parents=True)
    f = d / "params.json"
    if kind == "nested":
        f.write_text('{"format": 1, "params": ' + "[" * DEEP + "]" * DEEP + "}")
    elif kind == "nested-truncated":
        f.write_text('{"format": 1, "params": {"A": ' + "[" * DEEP)
    elif kind == "fifo":
        os.mkfifo(f)
    else:
        f.mkdir()
    with run_emulator(inst, tmp_path, "--state-dir", str(state), "--no-log") as proc:
        c = Client(inst)
        try:
            c.connect()
            assert c.get_param("GF_MAX_HOR_DIST") == 0.0   # the default
            c.set_param("GF_MAX_HOR_DIST", 55.0)          # and saving works again
        finally:
            c.close()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(20) == 0
    err = stderr_of(proc)
    lines = [ln for ln in err.splitlines() if "unreadable" in ln]
    assert len(lines) == 1 and "kept as params.json.corrupt-" in lines[0], err
    assert "Traceback" not in err and "recursion" not in err.lower().replace(
        "nested too deeply", ""), err
    assert len(list(d.glob("params.json.corrupt-*"))) == 1
    assert _saved(state, inst) == {"GF_MAX_HOR_DIST": 55.0}
