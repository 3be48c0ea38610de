"""One ULog per flight, as PX4's logger writes them (SDLOG_MODE):

-1 off; 0 (default) from arming to disarm; 1 from boot until the first disarm, then per
flight; 2 from boot until the emulator stops. Files go in the run's log folder beside the
.tlog: ``sysid<N>-<k>.ulg`` (k = 1, 2 ... in order). The log download lists them after
the vehicle's ULogs of earlier runs in the same log folder.

Each file: definitions (every topic's format, the info messages PX4 writes: sys_name,
ver_sw, ver_hw, sys_uuid ..., all parameters), then data: the topics of
`sitl.telemetry.ulog_topics` at their rates, every vehicle event as a logged string (its
MAV_SEVERITY as the log level), every parameter change as PX4 logs it (a ``P`` message),
every COMMAND_LONG / COMMAND_INT received as ``vehicle_command`` (from the MAVLink node's
frame tap), and a sync marker each second.

The app calls `sample` at `BASE_HZ` in sim time (exact instants, the truth CSV's too);
topics due at a sample are looked up in a precomputed schedule on the grid of sim time
(a 25 Hz topic at every multiple of 40 ms), on-change topics checked at `CHANGE_HZ`.
Reads `sitl.api.VehicleView` only.
"""
from __future__ import annotations

import functools
import hashlib
import logging
import platform
import struct
from pathlib import Path

import sitl
from sitl.api import Event, VehicleView
from sitl.telemetry import ulog_topics as tp
from sitl.telemetry.ulog import UlogWriter

BASE_HZ = tp.BASE_HZ
PERIOD_US = 1_000_000 // BASE_HZ   # [us] the sampler's period; schedules count from t = 0
CHANGE_HZ = 10                    # on-change topics are compared this often [Hz sim]
SW_RELEASE = (1 << 24) | (15 << 16) | (0 << 8) | 255   # as AUTOPILOT_VERSION (PX4 v1.15.0)
VER_SW = hashlib.sha1(f"sitl {sitl.__version__}".encode()).hexdigest()
_CMD_LONG = struct.Struct("<7fHBBB")        # COMMAND_LONG payload (33 bytes)
_CMD_INT = struct.Struct("<4fiifHBBBBB")    # COMMAND_INT payload (35 bytes)
OFF, PER_FLIGHT, BOOT_TO_DISARM, BOOT_TO_SHUTDOWN = -1, 0, 1, 2
log = logging.getLogger("sitl.ulog")


def _guarded(fn):
    """The logger's entry points run inside the vehicle's tick and the app's loop: a bug
    or a full disk is reported (the first few times) and never reaches the vehicle."""
    @functools.wraps(fn)
    def call(self, *a):
        try:
            return fn(self, *a)
        except Exception as e:
            self.errors += 1
            if self.errors <= 5:
                log.error("ULog %s: %s: %s", fn.__name__, type(e).__name__, e,
                          exc_info=self.errors == 1)
    return call
#: events after which the on-change topics (vehicle_status ...) are compared at once
STATE_EVENTS = frozenset({"arm", "disarm", "mode", "takeoff", "landed", "home_set", "crash",
                          "failsafe"})


def _none(v, s):
    return None


def info_messages(v: VehicleView) -> dict:
    """The ``I`` messages of a file (PX4's keys, and sitl_version)."""
    return {
        "sys_name": "PX4", "ver_hw": "PX4_SITL", "ver_sw": VER_SW,
        "ver_sw_release": SW_RELEASE, "ver_sw_branch": "sitl",
        "sys_os_name": platform.system(), "sys_os_ver_release": 0,
        "sys_toolchain": platform.python_implementation(),
        "sys_toolchain_ver": platform.python_version(),
        "sys_mcu": "sitl quadrotor emulator (Python)",
        "sys_uuid": hashlib.sha1(f"sitl vehicle {v.sysid}".encode()).hexdigest()[:36],
        "time_ref_utc": 0, "ver_data_format": 1, "sitl_version": sitl.__version__,
    }


class FlightUlog:
    """The ULog files of one vehicle. ``run_dir``: the run's log folder; ``epoch0_us``:
    Unix time [us] at sim time 0 (file dates, GPS UTC); ``logs``: the run's `LogSet` (its
    cap, flush and error handling cover the ULogs too)."""

    def __init__(self, run_dir: str | Path, vehicle: VehicleView, epoch0_us: int, logs=None):
        self.dir = Path(run_dir)
        self.logs = logs
        self.v = vehicle
        self.epoch0_us = int(epoch0_us)
        self.mode = int(vehicle.params["SDLOG_MODE"])
        self.w: UlogWriter | None = None
        self.files: list[tuple[Path, int]] = []      # (path, time_utc [s]) in order
        self._n = 0
        self._k = 0
        self._flew = False          # armed since this file opened
        self.errors = 0
        step = BASE_HZ // CHANGE_HZ
        self._change_every = step
        vehicle.subscribe(self.event)
        vehicle.params.subscribe(self.on_param)
        if self.mode >= BOOT_TO_DISARM:
            self._open()

    # --- files -------------------------------------------------------------------------
    def _open(self) -> None:
        v = self.v
        self._n += 1
        path = self.dir / f"sysid{v.sysid}-{self._n}.ulg"
        t0 = v.t_us
        w = UlogWriter(path, t0, self.logs)
        store = v.params
        params = [(p.name, store[p.name], p.kind == "int") for p in store.decls]
        w.definitions(tp.ALL_TOPICS, info_messages(v), params)
        self.w = w
        self.files.append((path, (self.epoch0_us + t0) // 1_000_000))
        self.s = tp.Sampler(self.epoch0_us)
        self.s.mav_type = int(store["MAV_TYPE"])
        self._flew = bool(v.armed)
        # rows [topic, build, msg_id (None: subscribed at its first sample), pack, size]
        rows = {t.name: [t, b, None, t.packer.pack, t.msg_size] for t, _hz, b in tp.TABLE}
        self._cmd_row = [tp.VEHICLE_COMMAND, None, None]
        self._due = [[rows[t.name] for t, hz, _ in tp.TABLE if hz and k % (BASE_HZ // hz) == 0]
                     for k in range(BASE_HZ)]
        # on-change rows: [row, last values, heartbeat every n base samples, min gap us, last t]
        self._changes = [[rows[t.name], None, BASE_HZ // tp.HEARTBEAT_HZ.get(t.name, 0)
                          if t.name in tp.HEARTBEAT_HZ else 0,
                          int(1e6 / tp.MAX_CHANGE_HZ[t.name]) if t.name in tp.MAX_CHANGE_HZ
                          else 0, -1 << 62]
                         for t, hz, _ in tp.TABLE if not hz]
        self._k = 0
        self._last_t = t0
        self._write_due(self._due[0], force_all=True)    # everything once, at the start

    def _close(self) -> None:
        if self.w is not None:
            self.w.close()
            self.w = None

    def close(self) -> None:
        self._close()

    def flush(self) -> None:
        if self.w is not None:
            self.w.flush()

    # --- sampling ----------------------------------------------------------------------
    @_guarded
    def sample(self) -> None:
        """Called at BASE_HZ sim time (every sample instant, logging or not)."""
        v = self.v
        w = self.w
        if w is None:
            if self.mode >= PER_FLIGHT and v.armed:
                self._open()
            return
        if v.armed:
            self._flew = True
        t = v.t_us
        if t <= self._last_t:
            return                 # opened at this instant (by the arming event)
        self._last_t = t
        final = not v.armed and self._flew and self.mode <= BOOT_TO_DISARM
        n, off = divmod(t, PERIOD_US)
        if off == 0:               # on the grid of sim time every rate divides
            self._k = n % BASE_HZ
            self._write_due(self._due[self._k], force_all=final)
        elif final:
            self._write_due((), force_all=True)
        if final:
            self._close()          # PX4 stops logging at disarm; the last sample above
        elif off == 0 and self._k == 0:
            w.sync()

    def _write_due(self, due, force_all: bool, changes: bool = False) -> None:
        """The rate topics in ``due``, and the on-change topics (all of them, whether
        changed or not, with ``force_all``: the first and last sample of a file)."""
        v, s, w = self.v, self.s, self.w
        s.t = v.t_us
        write = w.write_raw
        for row in due:
            try:
                vals = row[1](v, s)
            except Exception as e:  # one topic's bug: that topic stops, the others go on
                self._drop(row, e)
                continue
            if vals is not None:
                mid = row[2]
                if mid is None:
                    mid = row[2] = w.subscribe(row[0])
                write(row[3](row[4], 68, mid, *vals))     # the D message, one pack
        if force_all or changes or self._k % self._change_every == 0:
            t = s.t
            for ch in self._changes:
                row = ch[0]
                try:
                    vals = row[1](v, s)
                except Exception as e:
                    self._drop(row, e)
                    continue
                if vals is None:
                    continue
                key = vals[1:]
                beat = not changes and ch[2] and self._k % ch[2] == 0
                if key != ch[1] and t - ch[4] >= ch[3] or beat or force_all:
                    ch[1], ch[4] = key, t
                    self._put(w, row, vals)

    def _drop(self, row, e: Exception) -> None:
        self.errors += 1
        log.error("ULog topic %s dropped: %s: %s", row[0].name, type(e).__name__, e)
        row[1] = _none

    @staticmethod
    def _put(w: UlogWriter, row, vals) -> None:
        mid = row[2]
        if mid is None:
            mid = row[2] = w.subscribe(row[0])
        w.data(row[0], mid, vals)

    # --- what else goes in -------------------------------------------------------------
    @_guarded
    def event(self, ev: Event) -> None:
        """Every vehicle event as a logged string (an arming also opens the file)."""
        if self.w is None and ev.kind == "arm" and self.mode >= PER_FLIGHT:
            self._open()
        if self.w is not None:
            self.w.log(int(ev.severity), ev.t_us, ev.text or ev.kind)
            if ev.kind in STATE_EVENTS:     # PX4 publishes vehicle_status etc. at once
                self._write_due((), force_all=False, changes=True)

    @_guarded
    def on_param(self, name: str, value) -> None:
        if self.w is not None:
            p = self.v.params.decl(name)
            self.w.param_changed(name, value, p is not None and p.kind == "int")

    @_guarded
    def frame(self, frame: bytes, t_us: int) -> None:
        """MAVLink node tap of the received frames: COMMAND_LONG / COMMAND_INT ->
        vehicle_command; the others leave at the first test."""
        if len(frame) < 12 or frame[7] not in (75, 76) and frame[5] not in (75, 76) \
                or self.w is None:
            return
        if frame[0] == 0xFD and len(frame) >= 12:
            mid = frame[7] | frame[8] << 8 | frame[9] << 16
            src, comp, payload = frame[5], frame[6], frame[10:10 + frame[1]]
        elif frame[0] == 0xFE:
            mid, src, comp, payload = frame[5], frame[3], frame[4], frame[6:6 + frame[1]]
        else:
            return
        if mid == 76:
            f = _CMD_LONG.unpack(bytes(payload).ljust(_CMD_LONG.size, b"\0")[:_CMD_LONG.size])
            p, cmd, ts, tc, conf = f[:7], f[7], f[8], f[9], f[10]
            p5, p6 = p[4], p[5]
        elif mid == 75:
            f = _CMD_INT.unpack(bytes(payload).ljust(_CMD_INT.size, b"\0")[:_CMD_INT.size])
            p = f[:4] + (0.0, 0.0, f[6])
            p5, p6, cmd, ts, tc, conf = f[4] * 1e-7, f[5] * 1e-7, f[7], f[8], f[9], 0
        else:
            return
        if src == self.v.sysid or ts not in (0, self.v.sysid):
            return
        row = self._cmd_row
        self._put(self.w, row, (t_us, p5, p6, p[0], p[1], p[2], p[3], p[6], cmd, ts, tc, src,
                                comp, conf, True))

    # --- for the log download (sitl.mavlink.log_proto) -----------------------------------
    def _earlier(self) -> list[tuple[Path, int]]:
        """This vehicle's ULogs of earlier runs in the same log folder (PX4 keeps the logs
        of every boot on its SD card): (path, time_utc = file date [s]), oldest first."""
        out = []
        for path in sorted(self.dir.parent.glob(f"*/sysid{self.v.sysid}-*.ulg")):
            if path.parent != self.dir:
                try:
                    out.append((path, int(path.stat().st_mtime)))
                except OSError:
                    continue
        return out

    def entries(self) -> list[tuple[Path, int, int]]:
        """(path, size [B], time_utc [s]) of every stored ULog, oldest first: earlier runs',
        then this run's; the file being written is flushed first, so its size is what a
        download gets."""
        self.flush()
        out = []
        for path, t_utc in self._earlier() + self.files:
            try:
                out.append((path, path.stat().st_size, t_utc))
            except OSError:
                continue
        return out

    def erase(self) -> int:
        """Delete every stored ULog of this vehicle (earlier runs' too, as PX4 erases its
        card) but the one being written; returns the count."""
        keep, n = [], 0
        active = self.w.path if self.w is not None else None
        for path, t_utc in self._earlier() + self.files:
            if path == active:
                keep.append((path, t_utc))
                continue
            try:
                path.unlink()
                n += 1
            except OSError:
                pass
        self.files = keep
        return n
