"""The soak's attack phase (tools/soak.py runs it after the mission loop): what a hostile
or unlucky user does to a running emulator, each on a fresh emulator process (instance
given by the soak, + 1), logs on, signing on:

kill9   N cycles: arm, take off, change modes, fail a motor (crash: disarmed), ``kill -9``
        at a random moment after it; then every log file of the run must parse to its
        last whole record and the events CSV must hold every STATUSTEXT the client saw
        (zero lost events); the restart on the same state must come up.
diskcap an unsigned flood (PARAM_REQUEST_LIST, COMMAND_LONG arm, HEARTBEATs, from fresh
        source ports) with ``--log-max-mb 0.3``: the logs stop with exactly one line, the
        vehicle is not armed by the flood and still answers a signed command, no refused
        frame is in the .tlog.
"""
from __future__ import annotations

import csv
import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from sitl.client import LinkError, VehicleClient, api_port, vehicle_ports

REPO = Path(__file__).resolve().parent.parent


def tlog_whole(path: Path) -> tuple[bool, dict]:
    """(every record whole, {message id: count}) of a .tlog."""
    data, i, counts = path.read_bytes(), 0, {}
    while i < len(data):
        j = i + 8
        if j + 3 > len(data):
            return False, counts
        if data[j] == 0xFD:
            n = 10 + data[j + 1] + 2 + (13 if data[j + 2] & 1 else 0)
            mid = data[j + 7] | data[j + 8] << 8 | data[j + 9] << 16
        elif data[j] == 0xFE:
            n, mid = 6 + data[j + 1] + 2, data[j + 5]
        else:
            return False, counts
        if j + n > len(data):
            return False, counts
        counts[mid] = counts.get(mid, 0) + 1
        i = j + n
    return True, counts


def csv_whole(path: Path) -> tuple[bool, list[list[str]]]:
    text = path.read_text()
    rows = list(csv.reader(text.splitlines()))
    widths = {len(r) for r in rows}
    return text.endswith("\n") and len(widths) <= 1, rows


class Emu:
    """One `sitl run` child with logs, signing and its own state dir."""

    def __init__(self, instance: int, tmp: Path, key_file: Path, *args: str):
        self.instance = instance
        tmp.mkdir(parents=True, exist_ok=True)
        self.logs = tmp / "logs"
        self.err = tmp / f"stderr-{time.monotonic_ns()}.txt"
        cmd = [sys.executable, "-m", "sitl", "run", "--instance", str(instance), "--speed", "2",
               "--no-zenoh", "--log-dir", str(self.logs), "--state-dir", str(tmp / "state"),
               "--signing-key", str(key_file), *args]
        with open(self.err, "wb") as f:
            self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=f)
        self.before = set(self.logs.glob("*")) if self.logs.exists() else set()

    def run_dir(self) -> Path | None:
        new = [d for d in self.logs.glob(f"*-i{self.instance}") if d not in self.before]
        return max(new) if new else None

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def stderr(self) -> str:
        return self.err.read_text(errors="replace")


def _client(instance: int, key: bytes) -> VehicleClient:
    c = VehicleClient(api_port(instance), 1 + instance, rcvbuf=4 << 20)
    c.conn.setup_signing(key, sign_outgoing=True)
    c.connect(timeout_real=60, home=False)
    return c


def kill9_cycles(instance: int, tmp: Path, key: bytes, key_file: Path, cycles: int,
                 seed: int) -> dict:
    rng = random.Random(seed)
    out = {"kill9_cycles": 0, "kill9_lost_events": 0, "kill9_broken_files": 0,
           "kill9_failed_flights": 0, "kill9_restart_failures": 0}
    for k in range(cycles + 1):
        emu = Emu(instance, tmp, key_file)
        try:
            c = _client(instance, key)
        except LinkError:
            out["kill9_restart_failures"] += 1
            emu.stop()
            continue
        try:
            if k == cycles:  # the last start only shows the state survived the kills
                break
            try:
                c.set_param("MIS_TAKEOFF_ALT", 6.0, mav.MAV_PARAM_TYPE_REAL32)
                c.arm()
                nan = float("nan")
                c.command(mav.MAV_CMD_NAV_TAKEOFF, nan, 0, 0, nan, nan, nan, nan)
                c.wait(lambda: -c.pos[2] > 5.0 and c.mode == "HOLD", 60.0, "takeoff")
                c.set_mode("LAND")
                c.set_mode("HOLD")
                c.set_param("SIM_MOT1_LAMBDA", 0.0, mav.MAV_PARAM_TYPE_REAL32, wait=False)
                c.wait(lambda: not c.armed, 30.0, "the crash disarms")
                end = c.t + rng.uniform(0.0, 1.5)
                c.wait(lambda: c.t >= end, 5.0, "a random moment")
            except LinkError:
                out["kill9_failed_flights"] += 1
            os.kill(emu.proc.pid, signal.SIGKILL)
            emu.proc.wait(10)
            c.pump()
            texts = [t for _t, _s, t in c.texts]
        finally:
            c.close()
            emu.stop()
        out["kill9_cycles"] += 1
        d = emu.run_dir()
        sysid = 1 + instance
        ok_t, _ = tlog_whole(d / f"sysid{sysid}.tlog")
        ok_c, _ = csv_whole(d / f"sysid{sysid}.csv")
        ok_e, rows = csv_whole(d / f"sysid{sysid}-events.csv")
        out["kill9_broken_files"] += (not ok_t) + (not ok_c) + (not ok_e)
        logged = {r[3] for r in rows[1:] if len(r) == 4}
        out["kill9_lost_events"] += sum(1 for t in texts
                                        if t not in logged and not t.startswith("Signing"))
    return out


def disk_cap(instance: int, tmp: Path, key: bytes, key_file: Path, seconds: float = 6.0) -> dict:
    emu = Emu(instance, tmp, key_file, "--log-max-mb", "0.3")
    out = {"diskcap_cap_lines": 0, "diskcap_armed_by_flood": False,
           "diskcap_answers_after": False, "diskcap_refused_logged": -1, "diskcap_flood": 0}
    try:
        c = _client(instance, key)
        try:
            m = mav.MAVLink(None, srcSystem=77, srcComponent=1)
            frames = [mav.MAVLink_param_request_list_message(1 + instance, 1).pack(m),
                      mav.MAVLink_command_long_message(1 + instance, 1, 400, 0, 1, 0, 0, 0, 0,
                                                       0, 0).pack(m),
                      mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(m)]
            ports = vehicle_ports(instance)
            end, n = time.monotonic() + seconds, 0
            while time.monotonic() < end:
                with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # fresh port
                    s.sendto(frames[n % 3], ("127.0.0.1", ports[n % 2]))
                n += 1
                if n % 20 == 0:
                    c.pump()
                time.sleep(0.002)
            out["diskcap_flood"] = n
            out["diskcap_armed_by_flood"] = bool(c.armed)
            try:
                c.set_param("GF_MAX_HOR_DIST", 444.0, mav.MAV_PARAM_TYPE_REAL32)
                out["diskcap_answers_after"] = True
            except LinkError:
                pass
        finally:
            c.close()
    except LinkError:
        pass
    finally:
        emu.stop()
    out["diskcap_cap_lines"] = sum("log cap" in ln for ln in emu.stderr().splitlines())
    d = emu.run_dir()
    if d is not None:
        ok, counts = tlog_whole(d / f"sysid{1 + instance}.tlog")
        out["diskcap_refused_logged"] = counts.get(76, 0) if ok else -1
    return out

