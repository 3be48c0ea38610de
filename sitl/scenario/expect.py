"""Judging a run: the trajectory (`Trace`, from the emulator's ground-truth CSV when there
is one, else from the telemetry heard over MAVLink), what the runner did (`RunRecord`),
the metrics campaigns tabulate, and the scenario's expectations: which exist (`KEYS`), how
the ``expect`` mapping is read (`parse_expect`) and judged (`evaluate`, measured vs limit).

Frames and units: local NED from home [m], [m/s], angles in degrees in the results,
sim time [s] since vehicle boot.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sitl.scenario.expect_extra import check_photos, parse_photos, seg_dist, wrap180

CRASH_TOUCHDOWN_SPEED = 3.0  # [m/s] default (= SIM_CRASH_SPD's); RunRecord.crash_speed rules
CRASH_GROUND_TILT = 60.0     # [deg] tilt while on the ground counted as a crash
GROUND_ALT = 0.15            # [m] below this height the vehicle is taken to be on the ground


@dataclass
class Trace:
    """Columns of equal length, sorted by t. Optional columns may be empty."""

    source: str
    t: list = field(default_factory=list)
    n: list = field(default_factory=list)
    e: list = field(default_factory=list)
    d: list = field(default_factory=list)
    vd: list = field(default_factory=list)
    roll: list = field(default_factory=list)   # [rad]
    pitch: list = field(default_factory=list)  # [rad]
    yaw: list = field(default_factory=list)    # [rad]
    on_ground: list = field(default_factory=list)
    lam: list = field(default_factory=list)    # (l1..l4) per sample, or empty
    td: list = field(default_factory=list)     # [m/s] the model's touchdown speed, or empty

    def __len__(self) -> int:
        return len(self.t)

    def index_at(self, t: float) -> int:
        """First sample index with time >= t (len if none)."""
        import bisect
        return bisect.bisect_left(self.t, t)

    def tilt_deg(self, i: int) -> float:
        c = math.cos(self.roll[i]) * math.cos(self.pitch[i])
        return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def find_truth_csv(log_dir: str | Path) -> Path | None:
    """The ground-truth CSV the emulator wrote below ``log_dir`` (newest), if any."""
    files = [p for p in Path(log_dir).glob("**/sysid*.csv") if not p.name.endswith("-events.csv")]
    return max(files, key=lambda p: p.stat().st_mtime) if files else None


def trace_from_truth_csv(path: str | Path) -> Trace | None:
    """Read the columns this module needs by header name; None if they are not there
    (the header belongs to the app: read it rather than assuming an order)."""
    with open(path, newline="") as f:
        r = csv.reader(f)
        try:
            header = next(r)
        except StopIteration:
            return None
        col = {h: i for i, h in enumerate(header)}
        need = ("t_s", "n", "e", "d", "roll", "pitch", "yaw")
        if any(k not in col for k in need):
            return None
        tr = Trace(source=str(path))
        ivd, ig, itd = col.get("vd"), col.get("on_ground"), col.get("touchdown_speed")
        il = [col.get(f"lam{i}") for i in (1, 2, 3, 4)]
        for row in r:
            if len(row) != len(header):
                break  # a truncated last line of a killed run
            try:
                tr.t.append(float(row[col["t_s"]]))
                tr.n.append(float(row[col["n"]]))
                tr.e.append(float(row[col["e"]]))
                tr.d.append(float(row[col["d"]]))
                tr.roll.append(float(row[col["roll"]]))
                tr.pitch.append(float(row[col["pitch"]]))
                tr.yaw.append(float(row[col["yaw"]]))
                tr.vd.append(float(row[ivd]) if ivd is not None else 0.0)
                tr.on_ground.append(row[ig] in ("1", "True") if ig is not None
                                    else -tr.d[-1] < GROUND_ALT)
                if None not in il:
                    tr.lam.append(tuple(float(row[i]) for i in il))
                if itd is not None:
                    tr.td.append(float(row[itd]))
            except ValueError:
                break
    return tr if len(tr) else None


def trace_from_telemetry(pos: list, att: list) -> Trace:
    """Merge LOCAL_POSITION_NED and ATTITUDE samples (attitude held to the position time)."""
    tr = Trace(source="telemetry")
    j, last = 0, (0.0, 0.0, 0.0)
    for (t, n, e, d, _vn, _ve, vd) in pos:
        while j < len(att) and att[j][0] <= t:
            last = att[j][1:]
            j += 1
        tr.t.append(t); tr.n.append(n); tr.e.append(e); tr.d.append(d); tr.vd.append(vd)
        tr.roll.append(last[0]); tr.pitch.append(last[1]); tr.yaw.append(last[2])
        tr.on_ground.append(-d < GROUND_ALT)
    return tr


@dataclass
class RunRecord:
    """What happened in one run, as the runner saw it (times [s sim])."""

    name: str
    actions: list = field(default_factory=list)       # (t, step key, action, detail)
    labels: dict = field(default_factory=dict)        # label -> t
    waypoints: list = field(default_factory=list)     # (n, e, alt) of the last mission
    route: list = field(default_factory=list)         # (n, e) planned horizontal targets in order
    mission_start_t: float | None = None
    mission_complete_t: float | None = None
    start_t: float = 0.0                              # scenario start (t0 of `at` times)
    fault_t: float | None = None                      # first lambda step / motor failure
    crash_reported_t: float | None = None             # STATUSTEXT "crash"
    end_t: float = 0.0
    armed_at_end: bool = False
    landed_at_end: bool = False
    timeline_error: str | None = None                 # a wait that timed out, a refusal ...
    altitude_end_t: float | None = None               # first land/RTL after the fault
    crash_speed: float = CRASH_TOUCHDOWN_SPEED        # [m/s] the vehicle's SIM_CRASH_SPD
    home_ne: tuple = (0.0, 0.0)                       # [m] home at the end (HOME_POSITION x, y)
    photos: list = field(default_factory=list)        # (t, n, e, alt, index) per photo


def _route_dist(route, n, e) -> float:
    if not route:
        return math.nan
    if len(route) == 1:
        return math.hypot(n - route[0][0], e - route[0][1])
    return min(seg_dist(n, e, *route[k], *route[k + 1]) for k in range(len(route) - 1))


def crash_check(tr: Trace, crash_speed: float = CRASH_TOUCHDOWN_SPEED
                ) -> tuple[float | None, str, float]:
    """(time of the first crash or None, why, worst touchdown speed [m/s]). A crash is a
    ground contact faster than ``crash_speed`` [m/s] or a tilt beyond CRASH_GROUND_TILT
    while on the ground (judged from the trace, not from what the vehicle reports).

    The contact speed is the model's (truth log ``touchdown_speed``, rising at each harder
    contact); from telemetry, the fastest descent in the last metre above the ground."""
    worst = 0.0
    crash_t, why = None, ""
    v_near = 0.0        # [m/s] fastest descent near the ground since the last contact
    for i in range(len(tr)):
        v = None
        if tr.td:
            if tr.td[i] > (tr.td[i - 1] if i else 0.0):
                v = tr.td[i]
        elif not tr.on_ground[i]:
            v_near = max(v_near, tr.vd[i]) if -tr.d[i] < 1.0 else 0.0
        elif i > 0 and not tr.on_ground[i - 1]:  # touchdown
            v, v_near = max(v_near, tr.vd[i - 1], tr.vd[i]), 0.0
        if v is not None:
            worst = max(worst, v)
            if crash_speed > 0 and v > crash_speed and crash_t is None:
                crash_t, why = tr.t[i], f"touchdown at {v:.1f} m/s"
        if tr.on_ground[i]:
            tilt = tr.tilt_deg(i)
            if tilt > CRASH_GROUND_TILT and crash_t is None and tr.t[i] > 0.5:
                crash_t, why = tr.t[i], f"on the ground tilted {tilt:.0f} deg"
    return crash_t, why, worst


@dataclass
class Metrics:
    """Per-run numbers for campaign tables (NaN when not defined)."""

    max_alt_err: float = math.nan     # [m] after the fault (or whole flight if none)
    max_pos_err: float = math.nan     # [m] horizontal distance from the planned route
    t_recover: float = math.nan       # [s] from the fault until |alt err| stays < threshold
    max_tilt: float = math.nan        # [deg] in the air
    crashed: bool = False
    crash_t: float | None = None
    crash_why: str = ""
    touchdown_speed: float = 0.0      # [m/s] worst
    final_dist_home: float = math.nan  # [m] horizontal, at the end


def fault_window(rec: RunRecord, tr: Trace, settle: float = 0.0,
                 window: float | None = None) -> tuple[int, int, float]:
    """Sample range [i0, i1) judged after the fault, and the reference altitude [m] (mean
    height over the second before the fault: the scenarios fly level when faults go in)."""
    tf = rec.fault_t
    i_f = tr.index_at(tf)
    j = tr.index_at(tf - 1.0)
    hs = [-x for x in tr.d[j:max(i_f, j + 1)]] or [-tr.d[min(i_f, len(tr) - 1)]]
    ref = sum(hs) / len(hs)
    t_end = rec.altitude_end_t if rec.altitude_end_t is not None else rec.end_t
    if window is not None:
        t_end = min(t_end, tf + window)
    return tr.index_at(tf + settle), tr.index_at(t_end), ref


def compute_metrics(rec: RunRecord, tr: Trace, recover_threshold: float = 0.5) -> Metrics:
    m = Metrics()
    if not len(tr):
        return m
    m.crash_t, m.crash_why, m.touchdown_speed = crash_check(tr, rec.crash_speed)
    # The trajectory gives the impact; a vehicle report (flip detector) counts when the
    # trajectory shows none (e.g. the run ended before the vehicle reached the ground).
    if rec.crash_reported_t is not None and m.crash_t is None:
        m.crash_t, m.crash_why = rec.crash_reported_t, "the vehicle reported a crash"
    m.crashed = m.crash_t is not None
    tilts = [tr.tilt_deg(i) for i in range(len(tr)) if not tr.on_ground[i]]
    m.max_tilt = max(tilts) if tilts else 0.0
    m.final_dist_home = math.hypot(tr.n[-1] - rec.home_ne[0], tr.e[-1] - rec.home_ne[1])
    if rec.fault_t is not None:
        i0, i1, ref = fault_window(rec, tr)
        if m.crash_t is not None:
            i1 = min(i1, tr.index_at(m.crash_t))
        errs = [abs(-tr.d[i] - ref) for i in range(i0, i1)]
        m.max_alt_err = max(errs) if errs else math.nan
        pos = [_route_dist(rec.route, tr.n[i], tr.e[i]) for i in range(i0, i1)]
        m.max_pos_err = max(pos) if pos else math.nan
        if errs and not m.crashed:
            last_bad = max((k for k, x in enumerate(errs) if x >= recover_threshold), default=-1)
            if last_bad < len(errs) - 1:
                m.t_recover = (tr.t[i0 + last_bad + 1] - rec.fault_t) if last_bad >= 0 else 0.0
    return m


@dataclass
class Check:
    name: str
    ok: bool
    measured: float | None
    limit: float | None
    text: str

    def line(self) -> str:
        return f"{self.name}: {self.text}"


KEYS = ("mission_complete_within", "waypoints_reached", "lands_within",
        "alt_error_after_fault", "recovers_within", "max_position_error", "no_crash",
        "crash", "heading", "max_tilt", "ends_disarmed", "max_touchdown_speed", "photos")


def parse_expect(v, raw: Any, labels: set[str]) -> dict[str, dict]:
    """The scenario's ``expect`` mapping, validated (``v``: the schema's validator, whose
    errors name the file, the key and the reason) into {name: limits}.
    ``labels``: the timeline labels a check may refer to."""
    if raw is None:
        return {}
    v.mapping("expect", raw, KEYS)
    out: dict[str, dict] = {}
    for name, val in raw.items():
        k = f"expect.{name}"
        if name in ("mission_complete_within", "waypoints_reached", "lands_within",
                    "max_position_error", "max_touchdown_speed"):
            out[name] = {"max": v.num(k, val, 0.0, open_lo=True)}
        elif name == "max_tilt":
            out[name] = {"max": v.num(k, val, 0.0, 180.0, open_lo=True)}
        elif name == "alt_error_after_fault":
            val = val if isinstance(val, dict) else {"max": val}
            v.mapping(k, val, ("max", "settle", "window"), ("max",))
            out[name] = {"max": v.num(f"{k}.max", val["max"], 0.0, open_lo=True),
                         "settle": v.num(f"{k}.settle", val.get("settle", 0.0), 0.0),
                         "window": (v.num(f"{k}.window", val["window"], 0.0, open_lo=True)
                                    if "window" in val else None)}
        elif name == "recovers_within":
            val = val if isinstance(val, dict) else {"time": val}
            v.mapping(k, val, ("time", "threshold"), ("time",))
            out[name] = {"max": v.num(f"{k}.time", val["time"], 0.0, open_lo=True),
                         "threshold": v.num(f"{k}.threshold", val.get("threshold", 0.5), 0.0,
                                            open_lo=True)}
        elif name == "photos":
            out[name] = parse_photos(v, k, val)
        elif name in ("no_crash", "ends_disarmed"):
            if val is not True:
                raise v.err(k, "write `true` (omit the key to not check it)")
            out[name] = {}
        elif name == "crash":
            val = {"within": val} if not isinstance(val, dict) else val
            v.mapping(k, val, ("within",), ("within",))
            out[name] = {"max": v.num(f"{k}.within", val["within"], 0.0, open_lo=True)}
        elif name == "heading":
            v.mapping(k, val, ("target", "tol", "at"), ("target", "tol"))
            at = val.get("at", "end")
            if at != "end" and at not in labels:
                raise v.err(f"{k}.at", f"{at!r} is not a timeline label (labels: "
                                       f"{', '.join(sorted(labels)) or 'none'}; or 'end')")
            out[name] = {"target": v.num(f"{k}.target", val["target"], -360.0, 360.0),
                         "max": v.num(f"{k}.tol", val["tol"], 0.0, 180.0, open_lo=True),
                         "at": at}
    return out


def evaluate(expect: dict, rec: RunRecord, tr: Trace, met: Metrics) -> list[Check]:
    """One Check per expectation, in file order."""
    out: list[Check] = []
    for name, a in expect.items():
        lim = a.get("max")
        if name == "mission_complete_within":
            if rec.mission_start_t is None:
                out.append(Check(name, False, None, lim, "no mission was started"))
                continue
            if rec.mission_complete_t is None:
                out.append(Check(name, False, math.inf, lim,
                                 f"mission not complete (limit {lim:g} s)"))
                continue
            dt = rec.mission_complete_t - rec.mission_start_t
            out.append(Check(name, dt <= lim, dt, lim, f"{dt:.1f} s vs limit {lim:g} s"))
        elif name == "waypoints_reached":
            if not rec.waypoints:
                out.append(Check(name, False, None, lim, "no mission was uploaded"))
                continue
            i0 = tr.index_at(rec.mission_start_t or 0.0)
            worst, which = 0.0, 0
            for k, (wn, we, wa) in enumerate(rec.waypoints):
                dmin = min((math.dist((tr.n[i], tr.e[i], -tr.d[i]), (wn, we, wa))
                            for i in range(i0, len(tr))), default=math.inf)
                if dmin > worst:
                    worst, which = dmin, k
            out.append(Check(name, worst <= lim, worst, lim,
                             f"worst waypoint {which} missed by {worst:.2f} m vs limit {lim:g} m"))
        elif name == "lands_within":
            if not len(tr) or not tr.on_ground[-1]:
                h = -tr.d[-1] if len(tr) else math.nan
                out.append(Check(name, False, None, lim, f"not on the ground at the end "
                                                         f"(height {h:.1f} m)"))
                continue
            dist = met.final_dist_home
            out.append(Check(name, dist <= lim, dist, lim,
                             f"{dist:.2f} m from home vs limit {lim:g} m"))
        elif name in ("alt_error_after_fault", "recovers_within", "max_position_error"):
            if rec.fault_t is None:
                out.append(Check(name, False, None, lim, "no fault was injected"))
                continue
            if name == "alt_error_after_fault":
                i0, i1, ref = fault_window(rec, tr, a["settle"], a["window"])
                errs = [abs(-tr.d[i] - ref) for i in range(i0, i1)]
                v = max(errs) if errs else math.nan
                out.append(Check(name, bool(errs) and v <= lim, v, lim,
                                 f"{v:.2f} m vs limit {lim:g} m (reference {ref:.1f} m)"))
            elif name == "recovers_within":
                m2 = compute_metrics(rec, tr, a["threshold"])
                v = m2.t_recover
                ok = not math.isnan(v) and v <= lim
                txt = ("never recovered" if math.isnan(v) else f"{v:.1f} s") + \
                    f" to within {a['threshold']:g} m vs limit {lim:g} s"
                out.append(Check(name, ok, v, lim, txt))
            else:
                v = met.max_pos_err
                out.append(Check(name, not math.isnan(v) and v <= lim, v, lim,
                                 f"{v:.2f} m from the route vs limit {lim:g} m"))
        elif name == "no_crash":
            out.append(Check(name, not met.crashed, met.touchdown_speed, rec.crash_speed,
                             f"crashed at t={met.crash_t:.1f} s: {met.crash_why}" if met.crashed
                             else f"no crash (worst touchdown {met.touchdown_speed:.1f} m/s)"))
        elif name == "crash":
            t0 = rec.fault_t if rec.fault_t is not None else 0.0
            if not met.crashed:
                out.append(Check(name, False, None, lim, "expected a crash, none happened"))
            else:
                dt = met.crash_t - t0
                out.append(Check(name, dt <= lim, dt, lim,
                                 f"crash {dt:.1f} s after the fault vs limit {lim:g} s "
                                 f"({met.crash_why})"))
        elif name == "heading":
            t_at = rec.end_t if a["at"] == "end" else rec.labels.get(a["at"])
            if t_at is None or not len(tr):
                out.append(Check(name, False, None, lim, f"label {a['at']!r} never reached"))
                continue
            i = min(tr.index_at(t_at), len(tr) - 1)
            hdg = math.degrees(tr.yaw[i]) % 360.0
            err = abs(wrap180(hdg - a["target"]))
            out.append(Check(name, err <= lim, err, lim,
                             f"{hdg:.1f} deg at {a['at']}, off by {err:.1f} deg "
                             f"vs tolerance {lim:g} deg"))
        elif name == "max_tilt":
            v = met.max_tilt
            out.append(Check(name, v <= lim, v, lim, f"{v:.1f} deg vs limit {lim:g} deg"))
        elif name == "max_touchdown_speed":
            v = met.touchdown_speed
            out.append(Check(name, v <= lim, v, lim,
                             f"worst touchdown {v:.2f} m/s vs limit {lim:g} m/s"))
        elif name == "photos":
            out.append(Check(name, *check_photos(a, rec.photos)))
        elif name == "ends_disarmed":
            out.append(Check(name, not rec.armed_at_end, None, None,
                             "still armed at the end" if rec.armed_at_end else "disarmed"))
    return out
