#!/usr/bin/env python3
"""Soak test: fly missions in a loop for a long stretch of SIM time with fuzzed traffic
beside them, and report what leaked or broke.

    python tools/soak.py --duration 3600            # 1 h of sim time at --speed max
    python tools/soak.py --duration 300 --json out.json

It starts ``python -m sitl run --instance N --speed max --no-zenoh --no-log`` (saved
parameters in a temporary --state-dir), connects a pymavlink client on the API link
(udpin 127.0.0.1:14540+N) and repeats: upload a 6-item mission (takeoff 10 m, a 30 m
square, land) -> arm -> AUTO.MISSION -> wait for "complete, landed, disarmed". Beside it a
fuzzer sends, from fresh source ports each time (a flood of new peers), to both of the
vehicle's ports: random bytes, corrupted and truncated frames, unknown message ids, v1
frames, oversized datagrams, commands for other systems, unsupported commands, parameter
reads, endless and oversized mission uploads (only while the mission flies, so they
cannot cancel the client's own upload).

Reported: RSS at the start (after the first mission, when the heap has warmed up) and
the end, exceptions in the emulator's stderr, HEARTBEAT gaps (sim time between two
heartbeats > 1.5 s, timed by the sim clock carried in the telemetry), missions done, and
the datagrams the kernel dropped at this client's socket (a reader thread empties it, so
that a stalled client does not count as a vehicle that missed its heartbeats).
Targets (exit code 1 if missed): RSS growth < --max-rss-growth MB (5), no exceptions,
no heartbeat gaps, the emulator still running, at least one mission per 200 s of sim time.

Attacks (issue 15): the emulator runs with --signing-key and the client signs, so the
fuzzer is a stranger without the key; it also sweeps HEARTBEATs, PARAM_REQUEST_LISTs and
unsigned arms from fresh ports. Then an attack phase on instance + 1
(tools/soak_attacks.py): --kill9-cycles kill -9 cycles (zero lost events, every file whole,
every restart up) and a disk-cap flood (--log-max-mb reached with one line, vehicle
answers, nothing refused logged).
"""
from __future__ import annotations

import argparse
import json
import random
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(1, str(REPO / "tools"))

from pymavlink.dialects.v20 import common as mav  # noqa: E402

from sitl.api import FORCE_ARM_MAGIC, Mode  # noqa: E402
from sitl.client import LinkError, VehicleClient, api_port, vehicle_ports  # noqa: E402
from sitl.model.frames import Home  # noqa: E402

HB_GAP_MS = 1500           # [ms sim] a heartbeat interval above this is a gap
FAST_STREAMS = (30, 31, 32, 33, 36, 105, 375)  # ATTITUDE* .. ACTUATOR_OUTPUT_STATUS (50 Hz)
MISSION_TIMEOUT_S = 400.0  # [s sim] one mission, takeoff to disarmed
WALL_GUARD = 120.0         # [s wall] any single wait gives up after this
_EXC_RE = re.compile(r"Traceback \(most recent call last\)|^mavlink .+?: \w*(Error|Exception)\b")


def udp_drops(port: int) -> int:
    """Datagrams the kernel dropped at our socket on 127.0.0.1:port (receive buffer full:
    this client fell behind), from /proc/net/udp; -1 if unknown."""
    key = f"0100007F:{port:04X}"
    try:
        with open("/proc/net/udp") as f:
            for line in f:
                parts = line.split()
                if len(parts) > 12 and parts[1] == key:
                    return int(parts[-1])
    except OSError:
        pass
    return -1


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


class Fuzzer:
    """Hostile but protocol-legal-to-receive traffic to both of the vehicle's ports."""

    def __init__(self, instance: int, seed: int, rate_hz: float):
        self.rng = random.Random(seed)
        self.ports = vehicle_ports(instance)
        self.sysid = 1 + instance
        self.period = 1.0 / rate_hz if rate_hz > 0 else None
        self.next_t = time.monotonic()
        self.sent = 0
        self.mav = mav.MAVLink(None, srcSystem=200, srcComponent=1)
        self.mav1 = mav.MAVLink(None, srcSystem=201, srcComponent=1)
        self.mav1.WIRE_PROTOCOL_VERSION = "1.0"
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.signed = False

    def _frame(self, msg, v1: bool = False) -> bytes:
        self.mav.srcSystem = self.rng.randint(1, 254)
        return msg.pack(self.mav, force_mavlink1=v1)

    def _payload(self, flying: bool) -> bytes:
        r, s = self.rng, self.sysid
        k = r.randrange(17)
        if not flying and 11 <= k <= 13:  # uploads only while the mission flies
            k += 3
        # 14..16: unsigned sweeps from fresh ports: a HEARTBEAT (asks for a peer slot), a
        # whole parameter list (~110 replies), an arm (refused: unsigned)
        if k == 14:
            return self._frame(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
        if k == 15:
            return self._frame(mav.MAVLink_param_request_list_message(s, 1))
        if k == 16:  # refused without a signature; with --no-signing never sent
            if not self.signed:
                return self._frame(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
            return self._frame(mav.MAVLink_command_long_message(s, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        if k == 0:
            return r.randbytes(r.randint(1, 300))
        if k == 1:  # CRC broken
            b = bytearray(self._frame(mav.MAVLink_param_request_read_message(s, 1, b"GF_ACTION", -1)))
            b[r.randrange(len(b))] ^= 1 << r.randrange(8)
            return bytes(b)
        if k == 2:  # truncated
            b = self._frame(mav.MAVLink_command_long_message(s, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
            return b[:r.randint(1, len(b) - 1)]
        if k == 3:  # an id nobody knows, with a header that parses
            body = r.randbytes(r.randint(0, 40))
            mid = r.randint(20000, 0xFFFFFF)
            hdr = bytes([0xFD, len(body), 0, 0, 0, 7, 1, mid & 0xFF, (mid >> 8) & 0xFF, mid >> 16])
            return hdr + body + r.randbytes(2)
        if k == 4:
            name = "".join(r.choice("ABCDEFGHIJKLMNOPQRSTUVWXYZ_0123456789") for _ in range(r.randint(1, 16)))
            return self._frame(mav.MAVLink_param_request_read_message(s, 1, name.encode(), -1), v1=True)
        if k == 5:  # unsupported command for us
            return self._frame(mav.MAVLink_command_long_message(s, 1, r.randint(30000, 40000), 0,
                                                                 *[r.uniform(-1e6, 1e6) for _ in range(7)]))
        if k == 6:  # any command, for someone else
            return self._frame(mav.MAVLink_command_long_message(r.randint(100, 250), 1,
                                                                 r.choice((400, 21, 20, 176, 22)), 0,
                                                                 1, 0, 0, 0, 0, 0, 0))
        if k == 7:
            return r.randbytes(r.randint(2100, 4000))  # oversized
        if k == 8:
            return self._frame(mav.MAVLink_ping_message(r.getrandbits(63), r.getrandbits(32), 0, 0))
        if k == 9:
            return self._frame(mav.MAVLink_param_request_read_message(s, 1, b"", r.randint(-5, 5000)))
        if k == 10:
            return self._frame(mav.MAVLink_request_data_stream_message(s, 1, 0, 0, 0))
        if k == 11:  # an upload too large to accept
            return self._frame(mav.MAVLink_mission_count_message(s, 1, r.randint(1001, 65535), 0))
        if k == 12:  # an endless upload: begins, never finishes
            return self._frame(mav.MAVLink_mission_count_message(s, 1, 1000, 0))
        return self._frame(mav.MAVLink_mission_item_int_message(
            s, 1, r.randint(0, 999), 6, 16, 0, 1, 0, 0, 0, 0, 473977420, 85455940, 10.0, 0))

    def tick(self, flying: bool) -> None:
        if self.period is None:
            return
        now = time.monotonic()
        while self.next_t <= now:
            self.next_t += self.period
            data = self._payload(flying)
            port = self.rng.choice(self.ports)
            if self.rng.random() < 0.5:  # a brand-new source address
                with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                    s.sendto(data, ("127.0.0.1", port))
            else:
                self.sock.sendto(data, ("127.0.0.1", port))
            self.sent += 1
        if now - self.next_t > 1.0:
            self.next_t = now  # fell behind (slow machine): do not burst


class Soak:
    """The mission loop over the shared client (`sitl.client`; a reader thread takes the
    datagrams off the socket at once, so a busy machine that stalls the parser does not
    make the kernel drop telemetry, which would show up as heartbeat gaps the vehicle
    never had). The fuzzer runs on every step of every wait."""

    def __init__(self, args):
        self.args = args
        self.client = VehicleClient(api_port(args.instance), 1 + args.instance,
                                    reader_thread=True, rcvbuf=8 << 20)
        self.fuzz = Fuzzer(args.instance, args.seed, args.fuzz_rate)
        self.client.watch(on_pump=lambda: self.fuzz.tick(self.flying))
        self.origin: Home | None = None  # where the vehicle first was: the missions' centre
        self.flying = False
        self.missions = 0
        self.failed = 0
        self._next_report_ms = 600_000

    def wait(self, pred, sim_s: float) -> bool:
        """Pump until ``pred()`` or ``sim_s`` of sim time passed (wall guard too)."""
        try:
            self.client.wait(pred, sim_s, wall_s=WALL_GUARD, stall_s=WALL_GUARD)
            return True
        except LinkError:
            return False

    def items(self) -> list[dict]:
        """Takeoff 10 m, a 30 m square (2 s acceptance), land: MISSION_ITEM_INT fields."""
        pts = [(0, 0), (30, 0), (30, 30), (0, 30), (0, 0), (0, 0)]
        cmds = [mav.MAV_CMD_NAV_TAKEOFF] + [mav.MAV_CMD_NAV_WAYPOINT] * 4 + [mav.MAV_CMD_NAV_LAND]
        out = []
        for (n, e), cmd in zip(pts, cmds):
            lat, lon, _ = self.origin.ned_to_lla(n, e, 0.0)
            out.append({"frame": mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, "command": cmd,
                        "p2": 2.0 if cmd == mav.MAV_CMD_NAV_WAYPOINT else 0.0,
                        "x": int(round(lat * 1e7)), "y": int(round(lon * 1e7)), "z": 10.0})
        return out

    def upload(self) -> bool:
        try:
            self.client.upload_mission(self.items(), sim_s=25.0, resend_s=5.0)
            return True
        except LinkError:
            return False

    def command_ok(self, cmd: int, *p: float) -> bool:
        try:
            return self.client.command(cmd, *p, check=False, retries=2,
                                       sim_s=3.0) == mav.MAV_RESULT_ACCEPTED
        except LinkError:
            return False

    def one_mission(self) -> bool:
        c = self.client
        if not self.upload():
            return False
        if not self.wait(lambda: not c.armed and c.landed_state in (0, 1), 30.0):
            return False
        if not self.command_ok(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1):
            return False
        if not self.command_ok(mav.MAV_CMD_DO_SET_MODE, 1, Mode.MISSION.main, Mode.MISSION.sub):
            return False
        self.flying = True
        try:
            ok = self.wait(lambda: c.armed and c.landed_state == 2, 60.0)
            ok = ok and self.wait(lambda: not c.armed and c.landed_state == 1
                                  and c.mission_state == 5, MISSION_TIMEOUT_S)
        finally:
            self.flying = False
        return ok

    def recover(self) -> None:
        c = self.client
        self.command_ok(mav.MAV_CMD_NAV_LAND)
        self.wait(lambda: c.landed_state == 1, 120.0)
        self.command_ok(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_ARM_MAGIC)

    def run(self) -> None:
        c = self.client
        dur_ms = self.args.duration * 1000.0
        while c.t_ms < dur_ms:
            if self.one_mission():
                self.missions += 1
            else:
                self.failed += 1
                self.recover()
            if self.missions == 1 and self.rss0 is None:
                self.rss0 = rss_mb(self.pid)
                self.rss0_sim_s = c.t_ms / 1000.0
            if c.t_ms >= self._next_report_ms:
                self._next_report_ms = c.t_ms + 600_000
                print(f"soak: sim {c.t_ms / 1000:.0f} s, missions {self.missions} "
                      f"(failed {self.failed}), RSS {rss_mb(self.pid):.1f} MB, "
                      f"fuzz {self.fuzz.sent}", file=sys.stderr, flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=3600.0, help="sim seconds (default 3600)")
    ap.add_argument("--instance", type=int, default=36, help="emulator instance (default 36)")
    ap.add_argument("--speed", default="max", help="emulator --speed (default max)")
    ap.add_argument("--fuzz-rate", type=float, default=200.0,
                    help="fuzz datagrams per wall second (default 200; 0 = none)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--max-rss-growth", type=float, default=5.0, help="MB (default 5)")
    ap.add_argument("--json", metavar="FILE", help="also write the report here")
    ap.add_argument("--keep-logs", action="store_true", help="keep the emulator's stderr file")
    ap.add_argument("--no-signing", action="store_true",
                    help="run without MAVLink signing (default: signed client, unsigned fuzzer)")
    ap.add_argument("--kill9-cycles", type=int, default=3,
                    help="attack phase: kill -9 cycles on instance+1 (default 3; 0 = none)")
    ap.add_argument("--no-disk-cap", action="store_true",
                    help="skip the attack phase's log-cap flood on instance+1")
    args = ap.parse_args(argv)

    def on_term(_sig, _frame):  # stop the emulator too (the finally below)
        raise SystemExit(143)
    signal.signal(signal.SIGTERM, on_term)

    tmp = Path(tempfile.mkdtemp(prefix="sitl-soak-"))
    err_path = tmp / "stderr.txt"
    cmd = [sys.executable, "-m", "sitl", "run", "--instance", str(args.instance),
           "--speed", args.speed, "--no-zenoh", "--no-log",
           "--duration", str(args.duration + 600.0)]
    helptext = subprocess.run([sys.executable, "-m", "sitl", "run", "--help"], cwd=REPO,
                              capture_output=True, text=True).stdout
    if "--state-dir" in helptext:
        cmd += ["--state-dir", str(tmp / "state")]
    key = bytes(random.Random(args.seed).randrange(256) for _ in range(32))
    key_file = tmp / "signing.key"
    key_file.write_bytes(key)
    signed = not args.no_signing and "--signing-key" in helptext
    if signed:
        cmd += ["--signing-key", str(key_file)]
    w0 = time.monotonic()
    with open(err_path, "wb") as err:
        proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=err)
    soak = Soak(args)
    soak.pid, soak.rss0, soak.rss0_sim_s = proc.pid, None, 0.0
    c = soak.client
    if signed:
        c.conn.setup_signing(key, sign_outgoing=True)
        soak.fuzz.signed = True
    report: dict = {}
    drops, alive, rss1 = -1, False, float("nan")
    try:
        if not soak.wait(lambda: c.lat is not None and c.heartbeats > 0, 30.0):
            raise SystemExit(f"soak: no telemetry from the emulator; see {err_path}")
        soak.origin = Home(c.lat, c.lon, 0.0)
        # a battery that outlasts the soak (the default 5000 mAh would not)
        c.set_param("BAT1_CAPACITY", 100000.0, mav.MAV_PARAM_TYPE_REAL32, wait=False)
        # like MAVSDK, ask for what we use: the 50 Hz streams at 10 Hz on our link, so a
        # busy machine that stalls this client for a moment does not overflow its socket
        for mid in FAST_STREAMS:
            if not soak.command_ok(511, mid, 100_000):
                raise SystemExit(f"soak: SET_MESSAGE_INTERVAL {mid} refused")
        soak.run()
        alive = proc.poll() is None
        rss1 = rss_mb(proc.pid) if alive else float("nan")
        drops = udp_drops(api_port(args.instance))
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    text = err_path.read_text(errors="replace")
    exceptions = sum(1 for line in text.splitlines() if _EXC_RE.search(line))
    refused_lines = sum(1 for line in text.splitlines() if " refused " in line and "frames" in line)
    attacks: dict = {}
    if args.kill9_cycles > 0 or not args.no_disk_cap:
        import soak_attacks
        c.close()   # the attack phase's clients use other ports (instance + 1)
        if args.kill9_cycles > 0:
            attacks.update(soak_attacks.kill9_cycles(args.instance + 1, tmp / "kill9", key,
                                                     key_file, args.kill9_cycles, args.seed))
        if not args.no_disk_cap:
            attacks.update(soak_attacks.disk_cap(args.instance + 1, tmp / "cap", key, key_file))
    hb = c.hb_t_ms
    intervals = [b - a for a, b in zip(hb, hb[1:])]
    gaps = [(hb[k] / 1000.0, iv / 1000.0) for k, iv in enumerate(intervals) if iv > HB_GAP_MS]
    expected = int(round((hb[-1] - hb[0]) / 1000.0)) + 1 if hb else 0
    rss0 = soak.rss0 if soak.rss0 is not None else float("nan")
    report = {
        "sim_s": round(c.t_ms / 1000.0, 1), "wall_s": round(time.monotonic() - w0, 1),
        "missions_completed": soak.missions, "missions_failed": soak.failed,
        "rss_start_mb": round(rss0, 2), "rss_start_at_sim_s": round(soak.rss0_sim_s, 1),
        "rss_end_mb": round(rss1, 2), "rss_growth_mb": round(rss1 - rss0, 2),
        "exceptions": exceptions, "heartbeats": len(hb), "heartbeats_expected": expected,
        "heartbeat_gaps": len(gaps), "gaps_at_sim_s": gaps[:10],
        "client_socket_drops": drops, "client_max_backlog": c.max_backlog,
        "max_heartbeat_interval_s": round(max(intervals, default=0) / 1000.0, 3),
        "fuzz_datagrams": soak.fuzz.sent, "messages_received": c.received,
        "emulator_alive_at_end": alive, "emulator_exit": proc.returncode,
        "signed": signed, "refused_summary_lines": refused_lines, **attacks,
    }
    ok = (alive and exceptions == 0 and not gaps and report["rss_growth_mb"] < args.max_rss_growth
          and soak.missions >= max(1, int(args.duration // 200)))
    if "kill9_cycles" in attacks:   # zero lost events, whole files, every restart came up
        ok = ok and (attacks["kill9_cycles"] == args.kill9_cycles
                     and attacks["kill9_lost_events"] == 0 and attacks["kill9_broken_files"] == 0
                     and attacks["kill9_restart_failures"] == 0)
    if "diskcap_cap_lines" in attacks:
        ok = ok and (attacks["diskcap_cap_lines"] == 1 and not attacks["diskcap_armed_by_flood"]
                     and attacks["diskcap_answers_after"]
                     and attacks["diskcap_refused_logged"] == 0)
    report["ok"] = bool(ok)
    print(json.dumps(report, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
    if not ok or args.keep_logs:
        print(f"soak: emulator stderr kept in {err_path}", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
