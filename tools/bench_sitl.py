#!/usr/bin/env python3
"""Benchmarks of the whole emulator process, as a user runs it (`python -m sitl run`).

    python tools/bench_sitl.py                      # everything (about 4 minutes)
    python tools/bench_sitl.py --only rtf --seconds 60
    python tools/bench_sitl.py --only pacing --seconds 60
    python tools/bench_sitl.py --only fleet          # vehicles held in real time on one core
    python tools/bench_sitl.py --only memory

rtf     real-time factor at --speed max: default config (full model, RK2 at 250 Hz), controller,
        commander, both MAVLink links at their default rates, Zenoh and logs on; the vehicle
        is armed and hovering at 10 m for the whole measurement.
pacing  at --speed 1: sim/wall ratio over the window (drift), the emulator's own count of
        late chunks and its worst lag behind the deadline (the OS not scheduling it in
        time), the worst deviation as seen by the client (adds the client's own delays),
        and each stream's measured rate against its default.
ack     COMMAND_ACK round-trip latency at --speed 1 (p50, p99), 500 commands, up to the
        ACK's arrival in the client's socket (kernel timestamp).
fleet   largest --count N (all flying) that one process pinned to one core keeps in real
        time (sim/wall >= 0.99 over the window).
memory  resident memory of one process with 1 and with 20 vehicles: per-vehicle cost.
launch  wall time from spawning `sitl run --speed 1` to its first HEARTBEAT in the client's
        socket (the boot HEARTBEAT), and to the running vehicle's first (STANDBY).
mission rtf as above while flying the square mission (20 m legs at 10 m) instead of hovering.
campaign  runs per minute of a campaign of 30 s scenarios with --jobs 2 (`sitl campaign`),
        scaled by the yardstick measured just before and after it.
breakdown  in-process CPU time per sim second as the parts are added (vehicle, MAVLink,
        logs, Zenoh): where the time goes. Not in the default set.
profile in-process cProfile of the default configuration (MAVLink, logs, Zenoh) taking off
        and hovering at --speed max: the top functions by own time, and the share of each
        area (physics, control, MAVLink, logs, Zenoh ...). Not in the default set.

Every run first measures the machine's yardstick `ref` (`yardstick()`: the plain-float RK4
of the 12-state quadrotor at 1 ms, as ../shared/bench/ref_rk4.py, which is also run when
present, and must agree within 5 %), again at the end, and prints each target of issue 17
as a ratio to that ref with its pass/fail (`targets()`), so a figure means the same on a
busy and on a quiet day.

Instances --instance .. +5 are used (default 100), the fleet --fleet-instance .. +limit.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from pymavlink import mavutil  # noqa: E402

# Every emulator this tool starts (and any App it builds) keeps its parameters, signing
# stamps and lock files in a temporary state dir, never in the user's ~/.local/state/sitl.
if not os.environ.get("SITL_STATE_DIR", "").startswith(tempfile.gettempdir()):
    os.environ["SITL_STATE_DIR"] = tempfile.mkdtemp(prefix="sitl-tool-state-")

# --- the yardstick -------------------------------------------------------------------
# The machine-speed reference: one RK4 step [1 ms] of the 12-state quadrotor (position,
# velocity, Euler angles, body rates; thrust along body z, linear drag) in plain floats,
# the same arithmetic and the same per-stage list building as the shared ref_rk4.py, so
# that its steps/s match (checked in every run when that file is there).
_YM, _YIXX, _YIYY, _YIZZ = 0.5, 5.9e-3, 5.9e-3, 1.16e-3            # [kg], [kg m^2]
_YL, _YKYAW, _YKD, _YG = 0.255, 0.0024, 0.25, 9.81                   # [m], [m], [kg/s], [m/s^2]


def _yard_f(s, u):
    import math
    x, y, z, vx, vy, vz, ph, th, ps, p, q, r = s
    f1, f2, f3, f4 = u
    tm = (f1 + f2 + f3 + f4) / _YM
    tx, ty, tz = _YL * (f4 - f2), _YL * (f3 - f1), _YKYAW * (f1 - f2 + f3 - f4)
    cph, sph, cth, sth = math.cos(ph), math.sin(ph), math.cos(th), math.sin(th)
    cps, sps = math.cos(ps), math.sin(ps)
    kd = _YKD / _YM
    return (vx, vy, vz,
            tm * (cps * sth * cph + sps * sph) - kd * vx,
            tm * (sps * sth * cph - cps * sph) - kd * vy,
            tm * cth * cph - _YG - kd * vz,
            p + (sph * q + cph * r) * sth / cth, cph * q - sph * r, (sph * q + cph * r) / cth,
            (tx + (_YIYY - _YIZZ) * q * r) / _YIXX, (ty + (_YIZZ - _YIXX) * p * r) / _YIYY,
            (tz + (_YIXX - _YIYY) * p * q) / _YIZZ)


def _yard_rk4(s, u, dt=1e-3):
    k1 = _yard_f(s, u)
    h = 0.5 * dt
    k2 = _yard_f([a + h * b for a, b in zip(s, k1)], u)
    k3 = _yard_f([a + h * b for a, b in zip(s, k2)], u)
    k4 = _yard_f([a + dt * b for a, b in zip(s, k3)], u)
    d6 = dt / 6.0
    return [a + d6 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4)]


def yardstick(runs: int = 5, seconds: float = 1.0) -> float:
    """ref [steps/s]: median over ``runs`` runs of ``seconds`` wall each (as ref_rk4.py)."""
    u = (1.22625,) * 4
    rates = []
    for _ in range(runs):
        s = [0.0] * 12
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            for _ in range(1000):
                s = _yard_rk4(s, u)
            n += 1000
        rates.append(n / (time.perf_counter() - t0))
    return statistics.median(rates)


def shared_ref() -> float | None:
    """steps/s of the shared ../shared/bench/ref_rk4.py (a child process), None if absent."""
    for root in (REPO.parent, REPO.parent.parent):
        f = root / "shared" / "bench" / "ref_rk4.py"
        if f.is_file():
            out = subprocess.run([sys.executable, str(f)], capture_output=True, text=True,
                                 timeout=120).stdout
            m = re.search(r"ref: (\d+)", out)
            return float(m.group(1)) if m else None
    return None


SUMMARY = re.compile(r"([\d.]+) s sim in ([\d.]+) s wall")
PACING = re.compile(r"pacing: (\d+) of (\d+) chunks late, max lag ([\d.]+) ms")


class Emu:
    """A `sitl run` child process with its output in a temp folder."""

    def __init__(self, instance: int, *args: str, pin_cpu: int | None = None,
                 env: dict | None = None):
        self.tmp = Path(tempfile.mkdtemp(prefix="sitl-bench-"))
        cmd = [sys.executable, "-m", "sitl", "run", "--instance", str(instance),
               "--log-dir", str(self.tmp / "logs"), *args]
        if pin_cpu is not None and shutil.which("taskset"):
            cmd = ["taskset", "-c", str(pin_cpu)] + cmd
        self.err = open(self.tmp / "stderr.txt", "wb")
        self.t0 = time.monotonic()
        self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=self.err,
                                     env=env)

    def stop(self) -> str:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.err.close()
        return (self.tmp / "stderr.txt").read_text(errors="replace")

    def rss_mb(self) -> float:
        for line in Path(f"/proc/{self.proc.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
        return float("nan")

    def cpu_s(self) -> float:
        """CPU time (user + system, all threads) the process has used so far [s]."""
        f = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")

    def cleanup(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)


def connect(instance: int):
    from sitl.client import api_port
    return mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port(instance)}",
                                      source_system=245, source_component=190)


def takeoff(m, sysid: int, alt: float = 10.0, timeout: float = 10.0) -> bool:
    """Takeoff then arm (as QGC does) over the shared client (`sitl.client`) on ``m``;
    True once both are ACCEPTED (a refusal, e.g. not ready yet, is asked again)."""
    from sitl.client import LinkError, VehicleClient, WaitTimeout
    c = VehicleClient(0, sysid, conn=m, gcs_heartbeat=False)

    def accepted(cmd: int, *params: float) -> bool:
        for _ in range(20):
            try:
                if c.command(cmd, *params, check=False, sim_s=1.0) == 0:
                    return True
            except WaitTimeout:
                pass  # no ACK: ask again
        return False
    nan = float("nan")
    try:
        c.wait(lambda: c.heartbeats, None, "a HEARTBEAT", wall_s=timeout)
        return accepted(22, 0, 0, 0, nan, nan, nan, alt) and accepted(400, 1)
    except LinkError:
        return False


class Drain(threading.Thread):
    """Keep a link alive without parsing its traffic: read and drop datagrams, send a GCS
    heartbeat every ``hb_period`` wall seconds, and note (wall time, sim time) from each
    ATTITUDE frame (50 Hz of sim time; MAVLink 2 header: payload length in byte 1, msgid
    in bytes 7-9; time_boot_ms at payload offset 0), cheaply enough to keep up with any
    speed."""

    def __init__(self, m, hb_period: float = 0.02):
        super().__init__(daemon=True)
        self.m, self.hb_period, self.stop = m, hb_period, threading.Event()
        self.points: list[tuple[float, float]] = []
        self.heartbeats: list[float] = []   # wall times of the vehicle's HEARTBEATs

    def run(self) -> None:
        sock = self.m.port
        sock.settimeout(0.005)
        nxt = 0.0
        while not self.stop.is_set():
            try:
                data = sock.recv(65536)
                # A datagram may carry several frames (other senders pack them; sitl
                # sends one per datagram, as PX4): walk them by their length bytes.
                i, n = 0, len(data)
                while i + 12 <= n and data[i] == 0xFD:
                    plen = data[i + 1]
                    if data[i + 7:i + 10] == b"\x00\x00\x00":
                        self.heartbeats.append(time.monotonic())
                    elif data[i + 7:i + 10] == b"\x1e\x00\x00":   # ATTITUDE, 50 Hz
                        # MAVLink 2 drops trailing zero bytes of the payload: pad it back
                        payload = data[i + 10:i + 10 + plen] + bytes(4)
                        self.points.append((time.monotonic(),
                                            int.from_bytes(payload[0:4], "little") / 1e3))
                    i += 12 + plen + (13 if data[i + 2] & 1 else 0)
            except (socket.timeout, BlockingIOError):
                pass
            except OSError:
                return
            now = time.monotonic()
            if now >= nxt:
                self.m.mav.heartbeat_send(6, 8, 0, 0, 4)  # GCS, invalid autopilot
                nxt = now + self.hb_period

    def ratio(self, skip_wall: float = 0.5) -> tuple[float, float]:
        """sim/wall over the points after the first ``skip_wall`` s (stale buffered frames);
        also returns the sim span [s]."""
        pts = self.points
        if len(pts) < 3:
            return float("nan"), 0.0
        w_first = pts[0][0] + skip_wall
        pts = [p for p in pts if p[0] >= w_first] or pts
        (w0, s0), (w1, s1) = pts[0], pts[-1]
        return ((s1 - s0) / (w1 - w0) if w1 > w0 else float("nan")), s1 - s0

    def wait_sim(self, sim_s: float, timeout: float) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.ratio()[1] >= sim_s:
                return
            time.sleep(0.05)


def summary_of(stderr: str) -> tuple[float, float]:
    hits = SUMMARY.findall(stderr)
    if not hits:
        raise RuntimeError("no summary line from the emulator:\n" + stderr[-3000:])
    sim, wall = hits[-1]
    return float(sim), float(wall)


# --- benchmarks --------------------------------------------------------------------------
def fly_square(m, sysid: int, laps: int = 4, side: float = 20.0, alt: float = 10.0) -> bool:
    """Upload ``laps`` laps of a ``side`` m square at ``alt`` m (NAV_WAYPOINT, global
    relative-altitude frame) and start it: True once MISSION_START is ACCEPTED."""
    from sitl.client import LinkError, VehicleClient
    c = VehicleClient(0, sysid, conn=m, gcs_heartbeat=False)
    try:
        c.wait(lambda: c.home is not None, None, "HOME_POSITION", wall_s=10.0)
        c.wait(lambda: -c.pos[2] > alt - 1.0, None, "the climb", wall_s=30.0)
        items = []
        for _ in range(laps):
            for n, e in ((side, 0.0), (side, side), (0.0, side), (0.0, 0.0)):
                lat, lon = c.global_of(n, e)
                items.append(dict(frame=6, command=16, p2=1.0, x=round(lat * 1e7),
                                  y=round(lon * 1e7), z=alt))
        c.upload_mission(items)
        return c.command(300, 0, 0, check=False, sim_s=2.0) == 0
    except LinkError:
        return False


def _paused_ref(emu: "Emu") -> tuple[float, float]:
    """The yardstick [steps/s] (median of three 0.3 s runs) while ``emu`` is stopped (SIGSTOP: it gets
    the whole machine back after, and the two never share a core); also the pause [s]."""
    t0 = time.monotonic()
    os.kill(emu.proc.pid, signal.SIGSTOP)
    try:
        return yardstick(runs=3, seconds=0.3), time.monotonic() - t0
    finally:
        os.kill(emu.proc.pid, signal.SIGCONT)


def bench_rtf(inst: int, seconds: float, mission: bool = False, window_s: float = 10.0) -> dict:
    """--speed max, flying, Zenoh and logs on: sim/wall over ``seconds`` of sim time after
    take-off (hovering, or with ``mission`` flying the square), from the vehicle's own
    ATTITUDE time_boot_ms as received (50 Hz of sim time).

    The speed of this class of machine drifts within a minute (a neighbour's load): the
    measurement is cut into windows of ``window_s`` sim s, each between two yardstick runs
    taken while the emulator is paused, and each window's rtf is divided by the mean of
    its two yardsticks. ``ratio`` is the median of those ratios (the target's figure);
    ``rtf`` the sim/wall of all windows together."""
    m = connect(inst)
    emu = Emu(inst, "--speed", "max")
    try:
        flying = takeoff(m, 1 + inst)
        if mission:
            flying = flying and fly_square(m, 1 + inst)
        d = Drain(m)
        d.start()
        time.sleep(0.5)
        cpu0, n0 = emu.cpu_s(), len(d.points)
        n_win = max(1, round(seconds / window_s))
        refs, windows, paused = [], [], 0.0
        for _ in range(n_win):
            ref, dt = _paused_ref(emu)
            refs.append(ref)
            paused += dt
            w0 = time.monotonic() + 0.1       # frames of before the pause may arrive late
            end = time.monotonic() + seconds / n_win + 120
            pts: list = []
            while time.monotonic() < end and (len(pts) < 2
                                               or pts[-1][1] - pts[0][1] < seconds / n_win):
                time.sleep(0.02)
                k = len(pts)
                pts = [p for p in d.points[-(k + 4000):] if p[0] >= w0]
            windows.append((pts[-1][1] - pts[0][1], pts[-1][0] - pts[0][0])
                           if len(pts) > 1 else (0.0, float("nan")))
        ref, dt = _paused_ref(emu)
        refs.append(ref)
        paused += dt
        cpu1, n1 = emu.cpu_s(), len(d.points)
        d.stop.set()
        d.join()
        # sim seconds per CPU second of the emulator: what it would reach on an idle core
        pts = d.points[n0:n1]
        per_cpu = (pts[-1][1] - pts[0][1]) / (cpu1 - cpu0) if len(pts) > 1 else float("nan")
        err = emu.stop()
        sim, wall = summary_of(err)
        run = next((emu.tmp / "logs").glob("*"))
        last = (run / f"sysid{1 + inst}.csv").read_text().splitlines()[-1].split(",")
        ratios = [(ws / ww) / ((a + b) / 2e3) for (ws, ww), a, b
                  in zip(windows, refs, refs[1:]) if ww > 0]
        return {"rtf": sum(w[0] for w in windows) / sum(w[1] for w in windows),
                "ratio": statistics.median(ratios) if ratios else float("nan"),
                "windows": [{"sim_s": round(ws, 2), "rtf": round(ws / ww, 2),
                             "ref_before": round(a), "ref_after": round(b),
                             "ratio": round((ws / ww) / ((a + b) / 2e3), 3)}
                            for (ws, ww), a, b in zip(windows, refs, refs[1:]) if ww > 0],
                "rtf_per_cpu_s": per_cpu, "window_sim_s": sum(w[0] for w in windows),
                "whole_run_rtf": sim / (wall - paused),
                "armed_and_flying": flying, "alt_at_end_m": -float(last[6]),
                "mode_at_end": last[1]}
    finally:
        m.close()
        emu.stop()
        emu.cleanup()


def bench_pacing(inst: int, seconds: float) -> dict:
    """--speed 1: sim/wall ratio and stream rates measured on the API link."""
    try:
        from sitl.mavlink.streams import TABLE
        nominal = {d.name: d.hz for d in TABLE if d.hz > 0}
    except ImportError:
        nominal = {}
    m = connect(inst)
    emu = Emu(inst, "--speed", "1", "--no-zenoh")
    try:
        takeoff(m, 1 + inst)
        # let the climb finish, then measure
        t_settle = time.monotonic() + 3.0
        while time.monotonic() < t_settle:
            m.recv_match(blocking=True, timeout=0.1)
        counts: dict[str, int] = {}
        pts = []  # (wall, sim) from SYSTEM_TIME-like time_boot_ms of ATTITUDE
        w_start = time.monotonic()
        end = w_start + seconds
        while True:
            msg = m.recv_match(blocking=True, timeout=0.1)
            now = time.monotonic()
            if now >= end:
                break
            if msg is None or msg.get_srcSystem() != 1 + inst:
                continue
            t = msg.get_type()
            counts[t] = counts.get(t, 0) + 1
            if t == "ATTITUDE":
                pts.append((now, msg.time_boot_ms / 1e3))
        w_span = now - w_start
        # least-squares slope of sim time over wall time: robust to the odd late receipt
        # at either end of the window (a 60 ms stall there would read as 0.1 % by itself)
        n = len(pts)
        mw = sum(w for w, _ in pts) / n
        ms = sum(x for _, x in pts) / n
        ratio = (sum((w - mw) * (x - ms) for w, x in pts)
                 / sum((w - mw) ** 2 for w, _ in pts))
        # worst deviation of sim time from the fitted line (jitter of the pacing + receipt)
        dev = max(abs((x - ms) - ratio * (w - mw)) for w, x in pts)
        rates = {}
        for name, hz in sorted(nominal.items()):
            got = counts.get(name, 0) / w_span
            rates[name] = f"{got:.3f} Hz of {hz:g} ({(got / hz - 1) * 100:+.2f} %)"
        err = emu.stop()
        own = PACING.findall(err)
        late, chunks, lag = own[-1] if own else ("?", "?", "nan")
        return {"window_s": round(w_span, 2), "sim_per_wall": ratio,
                "drift_pct": (ratio - 1) * 100,
                "emulator_late_chunks": f"{late} of {chunks}",
                "emulator_max_lag_ms": float(lag),
                "client_max_deviation_ms": dev * 1e3, "streams": rates}
    finally:
        m.close()
        emu.stop()
        emu.cleanup()


SO_TIMESTAMP = getattr(socket, "SO_TIMESTAMP", 29)  # Linux value; Python may not export it


def bench_ack(inst: int, n: int = 500) -> dict:
    """COMMAND_LONG -> COMMAND_ACK round trips at --speed 1: from just before the send to
    the ACK's arrival in the client's socket (kernel receive timestamp: the client's own
    wake-up and parsing are not counted), matched on the raw MAVLink 2 header."""
    m = connect(inst)
    emu = Emu(inst, "--speed", "1")
    try:
        end = time.monotonic() + 10.0   # the running vehicle's, not the boot HEARTBEAT
        while time.monotonic() < end:
            hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if hb is not None and hb.get_srcComponent() == 1 and hb.system_status != 0:
                break
        sock = m.port
        sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMP, 1)
        lat = []
        for _ in range(n):
            sock.setblocking(False)
            try:
                while sock.recv(65536):
                    pass
            except BlockingIOError:
                pass
            sock.settimeout(1.0)
            t = time.time()
            m.mav.command_long_send(1 + inst, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
            try:
                while True:
                    data, anc, _, _ = sock.recvmsg(65536, socket.CMSG_SPACE(16))
                    if data[:1] == b"\xfd" and data[7:10] == b"\x4d\x00\x00":
                        t_rx = time.time()
                        for level, kind, raw in anc:
                            if level == socket.SOL_SOCKET and kind == SO_TIMESTAMP:
                                sec, usec = struct.unpack("qq", raw[:16])
                                t_rx = sec + usec * 1e-6
                        lat.append(t_rx - t)
                        break
            except socket.timeout:
                pass
            time.sleep(0.005)
        lat.sort()
        return {"n": len(lat), "p50_ms": statistics.median(lat) * 1e3,
                "p99_ms": lat[int(0.99 * len(lat)) - 1] * 1e3, "max_ms": lat[-1] * 1e3}
    finally:
        m.close()
        emu.stop()
        emu.cleanup()


def fleet_ok(inst: int, count: int, seconds: float) -> tuple[bool, float, float]:
    """Can one process on one core hold ``count`` flying vehicles in real time (sim/wall
    >= 0.98 over the window, and no vehicle's HEARTBEATs more than 1.2 s apart)? Also
    returns the ratio and the worst heartbeat gap [s wall]."""
    conns = [connect(inst + k) for k in range(count)]
    emu = Emu(inst, "--count", str(count), "--speed", "1", "--no-zenoh", "--no-log",
              pin_cpu=0)
    drains = []
    try:
        for k, m in enumerate(conns):
            takeoff(m, 1 + inst + k, timeout=5)
        for m in conns:
            d = Drain(m, hb_period=0.5)
            d.start()
            drains.append(d)
        time.sleep(3.0)  # climbing
        d0 = drains[0]
        d0.points.clear()
        w0 = time.monotonic()
        time.sleep(seconds)
        ratio, _ = d0.ratio(skip_wall=0.0)
        gap = 0.0
        for d in drains:
            hb = [w0] + [w for w in d.heartbeats if w >= w0] + [time.monotonic()]
            gap = max(gap, max(b - a for a, b in zip(hb, hb[1:])))
        return ratio >= 0.98 and gap < 1.2, ratio, gap
    finally:
        for d in drains:
            d.stop.set()
        for m in conns:
            m.close()
        emu.stop()
        emu.cleanup()


def bench_fleet(inst: int, seconds: float, start: int = 40, limit: int = 60,
                step: int = 5) -> dict:
    """Largest --count N held in real time (`fleet_ok`), from ``start`` up by ``step`` to
    ``limit`` (instances ``inst .. inst + N - 1``: keep inst + limit <= 250), or down."""
    # the emulator gets CPU 0; keep this client (N draining threads) off it, and give the
    # bench its cores back after (the parts after it, the campaign's --jobs 2, need both)
    cpus = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    if cpus is not None and (os.cpu_count() or 1) > 1:
        os.sched_setaffinity(0, set(range(1, os.cpu_count())))
    try:
        return _fleet_search(inst, seconds, start, limit, step)
    finally:
        if cpus is not None:
            os.sched_setaffinity(0, cpus)


def _fleet_search(inst: int, seconds: float, start: int, limit: int, step: int) -> dict:
    tried = {}

    def one(n: int) -> bool:
        ok, ratio, gap = fleet_ok(inst, n, seconds)
        tried[n] = {"sim_per_wall": round(ratio, 4), "max_heartbeat_gap_s": round(gap, 3)}
        print(f"  fleet: {n} vehicles -> sim/wall {ratio:.4f}, heartbeat gap {gap:.2f} s",
              file=sys.stderr)
        return ok
    best, n = 0, start
    if one(n):
        best = n
        while n < limit:
            n = min(limit, n + step)
            if not one(n):
                break
            best = n
    else:
        while n > 1:
            n = max(1, n - step)
            if one(n):
                best = n
                break
    return {"vehicles_per_core": best, "tried": tried}


def bench_memory(inst: int, big: int = 20) -> dict:
    out = {}
    for n in (1, big):
        emu = Emu(inst, "--count", str(n), "--speed", "1", "--no-log")
        try:
            m = connect(inst)
            m.wait_heartbeat(timeout=15)
            m.close()
            time.sleep(2.0)
            out[n] = emu.rss_mb()
        finally:
            emu.stop()
            emu.cleanup()
    return {"rss_1_mb": out[1], f"rss_{big}_mb": out[big],
            "per_vehicle_mb": (out[big] - out[1]) / (big - 1)}


def bench_breakdown(inst: int, seconds: float = 15.0, reps: int = 3) -> dict:
    """In-process: CPU time per sim second of one vehicle (take-off to 10 m, then hover) as
    the parts are added (best of ``reps``): where the time of the --speed max figure goes."""
    from sitl.app import App
    from sitl.clock import MaxSpeedClock
    from sitl.config import load_config

    cfg = load_config()
    parts = (("vehicle", dict(mavlink=False)), ("+mavlink", {}),
             ("+logs", dict(log_dir=tempfile.mkdtemp(prefix="sitl-bench-"))),
             ("+zenoh", dict(log_dir=tempfile.mkdtemp(prefix="sitl-bench-"), zenoh=True)))
    best: dict[str, float] = {}
    for _ in range(reps):
        for name, kw in parts:
            app = App(cfg, MaxSpeedClock(), instance=inst, **kw)
            v = app.slots[0].vehicle
            app.at(100_000, v.commander.arm)
            app.at(200_000, lambda c=v.commander: c.takeoff(10.0))
            c0 = time.process_time()
            app.run_sync(until_us=int(seconds * 1e6))
            cpu = time.process_time() - c0
            best[name] = min(best.get(name, 1e9), cpu)
    for _, kw in parts:
        if "log_dir" in kw:
            shutil.rmtree(kw["log_dir"], ignore_errors=True)
    return {name: f"{cpu / seconds * 1e3:.2f} ms CPU per sim s (RTF {seconds / cpu:.1f})"
            for name, cpu in best.items()}


def bench_launch(inst: int, runs: int = 3) -> dict:
    """Wall time from spawning ``python -m sitl run --speed 1`` (the README's command:
    Zenoh and logs on) to the first HEARTBEAT in a client socket bound before, and to the
    first HEARTBEAT of the running vehicle (MAV_STATE_STANDBY; the boot HEARTBEAT,
    `sitl.mavlink.boot`, goes out before the vehicle is built); medians of ``runs``. In
    this environment as it is, and, for information, with a bytecode cache
    (PYTHONPYCACHEPREFIX, warmed by one launch first), as an installed package has: with
    PYTHONDONTWRITEBYTECODE=1 and a source checkout, every launch compiles each sitl module
    again."""
    plain = _launch_times(inst, runs)
    cache = tempfile.mkdtemp(prefix="sitl-bench-pyc-")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = cache
    try:
        _launch_times(inst, 1, env)            # writes the cache
        cached = _launch_times(inst, runs, env)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    med = lambda ts: statistics.median(ts) if ts else float("nan")  # noqa: E731
    return {"first_heartbeat_s": med([a for a, _ in plain]),
            "ready_s": med([b for _, b in plain]),
            "runs_s": [[round(a, 3), round(b, 3)] for a, b in plain],
            "with_bytecode_cache_s": med([a for a, _ in cached]),
            "with_bytecode_cache_ready_s": med([b for _, b in cached]),
            "bytecode_written_here": not os.environ.get("PYTHONDONTWRITEBYTECODE")}


def _launch_times(inst: int, runs: int, env: dict | None = None) -> list[tuple]:
    """(first HEARTBEAT, first HEARTBEAT of compid 1 past MAV_STATE_UNINIT) [s] per launch."""
    from sitl.client import api_port
    times = []
    for _ in range(runs):
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", api_port(inst)))
        sock.settimeout(0.05)
        emu = Emu(inst, "--speed", "1", env=env)
        first = None
        try:
            end = emu.t0 + 20.0
            while time.monotonic() < end:
                try:
                    data = sock.recv(65536)
                except socket.timeout:
                    continue
                if data[:1] != b"\xfd" or data[7:10] != b"\x00\x00\x00":
                    continue          # MAVLink 2 HEARTBEATs only
                t = time.monotonic() - emu.t0
                first = t if first is None else first
                status = (data[10:10 + data[1]] + bytes(9))[7]
                if data[6] == 1 and status != 0:    # the autopilot, past the boot's UNINIT
                    times.append((first, t))
                    break
        finally:
            sock.close()
            emu.stop()
            emu.cleanup()
    return times


def bench_campaign(inst: int, runs: int = 12, jobs: int = 2) -> dict:
    """``sitl campaign`` of ``runs`` runs of the shipped 30 s hover scenario
    (configs/campaigns/lambda_sweep.yaml, --limit) with ``jobs`` workers: runs per minute
    of wall time, from the command's start to its exit."""
    out = Path(tempfile.mkdtemp(prefix="sitl-bench-camp-"))
    cmd = [sys.executable, "-m", "sitl", "campaign",
           str(REPO / "configs" / "campaigns" / "lambda_sweep.yaml"), "--jobs", str(jobs),
           "--limit", str(runs), "--out", str(out / "c"), "--no-progress",
           "--instances", f"{inst}-{inst + 2 * jobs + 1}"]
    ref_before = yardstick(runs=3, seconds=0.3)
    t0 = time.monotonic()
    p = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    wall = time.monotonic() - t0
    ref_after = yardstick(runs=3, seconds=0.3)
    rows = []
    csv_path = out / "c" / "results.csv"
    if csv_path.is_file():
        import csv
        rows = list(csv.DictReader(csv_path.open()))
    shutil.rmtree(out, ignore_errors=True)
    passed = sum(r.get("passed") in ("True", "true", "1") for r in rows)
    return {"runs": len(rows), "passed": passed, "wall_s": round(wall, 2),
            "runs_per_min": len(rows) / wall * 60.0 if rows else 0.0,
            "exit_code": p.returncode,
            # the yardstick just before and after: the machine's speed over the run itself
            "ref": round((ref_before + ref_after) / 2.0),
            "ref_before_after": [round(ref_before), round(ref_after)],
            **({"stderr_tail": p.stderr[-800:]} if p.returncode not in (0, 1) else {})}


#: Areas of the profile: the first matching path fragment names a function's area.
AREAS = (("physics", ("sitl/model/", "<rk4")), ("control", ("sitl/control/",)),
         ("commander", ("sitl/commander/", "sitl/mission/", "sitl/failsafe", "sitl/battery")),
         ("vehicle tick", ("sitl/vehicle.py",)), ("sensors", ("sitl/sensors/", "random.py")),
         ("mavlink", ("sitl/mavlink/", "pymavlink", "socket")),
         ("logs", ("sitl/telemetry/flightlog", "sitl/telemetry/tlog", "sitl/telemetry/logfile")),
         ("zenoh", ("zenoh",)), ("app loop", ("sitl/app.py", "sitl/clock.py", "asyncio")))


def bench_profile(inst: int, seconds: float = 10.0, top: int = 25) -> dict:
    """cProfile of one in-process App (MAVLink, logs, Zenoh; --speed max) taking off to
    10 m and hovering for ``seconds`` of sim time: the ``top`` functions by own time
    (printed), and each area's share of the total own time."""
    import cProfile
    import io
    import pstats

    from sitl.app import App
    from sitl.clock import MaxSpeedClock
    from sitl.config import load_config

    logs = tempfile.mkdtemp(prefix="sitl-bench-")
    try:
        zen = True
        try:
            import zenoh  # noqa: F401
        except ImportError:
            zen = False
        app = App(load_config(), MaxSpeedClock(), instance=inst, log_dir=logs, zenoh=zen)
        v = app.slots[0].vehicle
        app.at(100_000, v.commander.arm)
        app.at(200_000, lambda c=v.commander: c.takeoff(10.0))
        pr = cProfile.Profile()
        c0 = time.process_time()
        pr.enable()
        app.run_sync(until_us=int(seconds * 1e6))
        pr.disable()
        cpu = time.process_time() - c0
    finally:
        shutil.rmtree(logs, ignore_errors=True)
    st = pstats.Stats(pr)
    buf = io.StringIO()
    pstats.Stats(pr, stream=buf).sort_stats("tottime").print_stats(top)
    print(buf.getvalue(), file=sys.stderr)
    total = sum(v[2] for v in st.stats.values())
    share: dict[str, float] = {}
    for (path, _line, fn), v in st.stats.items():
        where = f"{path}:{fn}"
        area = next((a for a, keys in AREAS if any(k in where for k in keys)), "other")
        share[area] = share.get(area, 0.0) + v[2]
    return {"cpu_s_profiled": round(cpu, 3), "sim_s": seconds, "zenoh": zen,
            "share_pct": {a: round(100 * t / total, 1)
                          for a, t in sorted(share.items(), key=lambda kv: -kv[1])}}


def targets(res: dict, ref: float) -> list[tuple[str, str, bool | None]]:
    """Issue 17's targets as (what, measured vs limit, pass) from this run's ``res`` and
    ``ref`` [steps/s]; a part not run gives no line."""
    out = []
    k = ref / 1000.0
    for part in ("rtf", "mission"):
        if part in res:
            r = res[part]["ratio"]    # each window against the yardstick around it
            out.append((f"{part}: rtf / (ref/1000) >= 0.5 (floor 0.38)",
                        f"median of {len(res[part]['windows'])} windows {r:.3f} "
                        f"(all windows {res[part]['rtf']:.1f}x / run ref {k:.1f} = "
                        f"{res[part]['rtf'] / k:.3f})", r >= 0.5))
    if "fleet" in res:
        need = 60 * ref / 130e3
        n = res["fleet"]["vehicles_per_core"]
        out.append(("fleet: vehicles per core >= 60 x ref/130k",
                    f"{n} vs {need:.1f}", n >= need))
    if "campaign" in res:
        # the issue's figures are at ref ~130k, its targets ratios in one run: scaled as
        # the fleet's, by the yardstick measured around the campaign (this VM's speed
        # drifts within minutes); the raw figure and the scaling by the run's ref too
        c = res["campaign"]
        r, rc = c["runs_per_min"], c.get("ref", ref)
        out.append(("campaign: runs/min of 30 s scenarios, --jobs 2, x 130k/ref >= 200",
                    f"{r:.1f} raw, x130k/ref around it ({rc / 1e3:.1f}k): {r * 130e3 / rc:.1f}"
                    f" (by the run's ref: {r * 130e3 / ref:.1f})", r * 130e3 / rc >= 200))
    if "launch" in res:
        L = res["launch"]
        t = L["first_heartbeat_s"]
        out.append(("launch: first HEARTBEAT < 0.5 s", f"{t:.3f} s; vehicle up (STANDBY) "
                    f"{L['ready_s']:.3f} s (with a bytecode cache, as installed: "
                    f"{L['with_bytecode_cache_s']:.3f} / {L['with_bytecode_cache_ready_s']:.3f}"
                    " s)", t < 0.5))
    if "ack" in res:
        p = res["ack"]["p99_ms"]
        out.append(("ack: p99 < 5 ms at --speed 1", f"{p:.2f} ms", p < 5.0))
    if "pacing" in res:
        d = res["pacing"]["drift_pct"]
        out.append(("pacing: |drift| < 0.1 %", f"{d:+.4f} %", abs(d) < 0.1))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Benchmark the sitl emulator (see module doc).")
    ap.add_argument("--only", default="rtf,mission,pacing,ack,fleet,memory,launch,campaign",
                    help="comma-separated subset of rtf,mission,pacing,ack,fleet,memory,"
                         "launch,campaign,breakdown,profile")
    ap.add_argument("--seconds", type=float, default=60.0,
                    help="measurement window for rtf (sim s) and pacing (wall s) (default 60)")
    ap.add_argument("--fleet-seconds", type=float, default=10.0,
                    help="measurement window of each fleet size (default 10)")
    ap.add_argument("--fleet-start", type=int, default=40, help="first fleet size tried")
    ap.add_argument("--fleet-step", type=int, default=5, help="fleet size step")
    ap.add_argument("--fleet-limit", type=int, default=80, help="largest fleet size tried")
    ap.add_argument("--fleet-instance", type=int, default=190,
                    help="first instance of the fleet (default 190: 190..249 hold 60)")
    ap.add_argument("--campaign-runs", type=int, default=40,
                    help="runs of the campaign part (default 40: a 12-run campaign's "
                         "wall time is a third start-up, pool and imports)")
    ap.add_argument("--profile-seconds", type=float, default=10.0,
                    help="sim seconds profiled (default 10)")
    ap.add_argument("--instance", type=int, default=100, help="first instance (default 100)")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    a = ap.parse_args(argv)
    results = {"python": sys.version.split()[0], "cpus": os.cpu_count()}
    print("bench: ref (yardstick) ...", file=sys.stderr, flush=True)
    ref0 = yardstick()
    shared = shared_ref()
    for part in a.only.split(","):
        print(f"bench: {part} ...", file=sys.stderr, flush=True)
        if part == "rtf":
            results["rtf"] = bench_rtf(a.instance, a.seconds)
        elif part == "mission":
            results["mission"] = bench_rtf(a.instance, a.seconds, mission=True)
        elif part == "pacing":
            results["pacing"] = bench_pacing(a.instance, a.seconds)
        elif part == "ack":
            results["ack"] = bench_ack(a.instance)
        elif part == "fleet":
            results["fleet"] = bench_fleet(a.fleet_instance, a.fleet_seconds, start=a.fleet_start,
                                           limit=a.fleet_limit, step=a.fleet_step)
        elif part == "memory":
            results["memory"] = bench_memory(a.instance)
        elif part == "launch":
            results["launch"] = bench_launch(a.instance)
        elif part == "campaign":
            results["campaign"] = bench_campaign(a.instance, a.campaign_runs)
        elif part == "breakdown":
            results["breakdown"] = bench_breakdown(a.instance)
        elif part == "profile":
            results["profile"] = bench_profile(a.instance, a.profile_seconds)
        else:
            ap.error(f"unknown part {part!r}")
        print(json.dumps({part: results[part]}, indent=1), flush=True)
    # the agreement check alternates the two (the machine's load changes by the second)
    ours, theirs = [ref0], [shared] if shared else []
    for _ in range(2 if shared else 0):
        ours.append(yardstick())
        theirs.append(shared_ref() or float("nan"))
    ref1 = yardstick()
    ref = (ref0 + ref1) / 2.0
    shared = statistics.median(theirs) if theirs else None
    ref0 = statistics.median(ours)
    results["ref"] = {"steps_per_s": round(ref), "before": round(ours[0]),
                      "after": round(ref1), "ours_median": round(ref0),
                      "shared_ref_rk4_median": shared,
                      "agrees_within_5pct": None if shared is None
                      else abs(ref0 / shared - 1.0) < 0.05}
    print(f"ref: {ref:.0f} steps/s (yardstick before {ours[0]:.0f}, after {ref1:.0f}; "
          f"alternated with the shared ref_rk4.py: ours {ref0:.0f}, shared "
          f"{'absent' if shared is None else f'{shared:.0f}'})")
    for what, got, ok in targets(results, ref):
        results.setdefault("targets", {})[what] = {"measured": got, "pass": ok}
        print(f"{'PASS' if ok else 'FAIL'}  {what}: {got}")
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
