"""In-process flights for the motor-diagnosis scenarios of issue 14 (tests/test_diagnosis_*.py
and tools/bench_diagnosis.py): a Vehicle from the default config (default sensor noise),
seeded, flown in sim time, no sockets. Every function returns plain numbers."""
from __future__ import annotations

import math

from sitl.api import MissionItem
from sitl.config import load_config
from sitl.mission import store as ms
from sitl.vehicle import Vehicle
from tests.flight_helpers import run_for as run, wait_until as until  # noqa: F401


def vehicle(seed: int = 0, params: dict | None = None) -> Vehicle:
    v = Vehicle(load_config(), seed=seed)
    for k, val in (params or {}).items():
        assert v.params.set(k, val) is None, k
    return v


def hover(seed: int = 0, alt: float = 10.0, params: dict | None = None,
          settle: float = 3.0) -> Vehicle:
    v = vehicle(seed, params)
    run(v, 0.2)
    assert v.arm().ok and v.takeoff(alt).ok
    until(v, lambda v: v.mode.name == "HOLD", 30.0)
    run(v, settle)
    return v


def wp(v: Vehicle, seq: int, n: float, e: float, alt: float, cmd: int = 16) -> MissionItem:
    lat, lon, _ = v.home.ned_to_lla(n, e, 0.0)
    return MissionItem(seq=seq, frame=6, command=cmd, param4=math.nan,
                       x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=alt)


def fly_mission(v: Vehicle, pts, alt: float = 10.0, each=None, timeout: float = 600.0,
                speed: float | None = None) -> float:
    """Upload pts [(n, e) m] as waypoints at alt [m], start from the ground or the air, fly
    to completion; returns the sim time [s]."""
    items = [wp(v, i, n, e, alt) for i, (n, e) in enumerate(pts)]
    if speed is not None:
        items.insert(0, MissionItem(seq=0, frame=2, command=178, param1=1.0, param2=speed,
                                    z=math.nan))
        items = [MissionItem(**{**it.__dict__, "seq": i}) for i, it in enumerate(items)]
    assert v.mission_set(items).ok
    if not v.armed:
        run(v, 0.2)
        assert v.arm().ok
    assert v.mission_start().ok
    t0 = v.t_us
    while v.mission_state != ms.COMPLETE:
        run(v, 0.1, each)
        assert (v.t_us - t0) / 1e6 < timeout, "mission did not complete"
    return (v.t_us - t0) / 1e6


SQUARE = [(0.0, 0.0), (40.0, 0.0), (40.0, 40.0), (0.0, 40.0), (0.0, 0.0)]


def survey(legs: int = 6, length: float = 60.0, spacing: float = 8.0):
    pts = []
    for k in range(legs):
        a, b = (0.0, length) if k % 2 == 0 else (length, 0.0)
        pts += [(a, k * spacing), (b, k * spacing)]
    return pts


class DiagWatch:
    """Per tick: first time [s after t0] each motor is flagged, isolation events, the
    worst |lam_hat - lam| per motor after ``after`` [s]."""

    def __init__(self, v: Vehicle, lam=(1.0, 1.0, 1.0, 1.0), after: float = 0.0) -> None:
        self.t0 = v.t_us
        self.lam = lam
        self.after = after
        self.flag_t = [None] * 4
        self.worst = [0.0] * 4
        self.conv_t = [0.0] * 4     # last time the estimate was outside 0.05 (+ one step)

    def __call__(self, v: Vehicle) -> None:
        d = v.diagnosis
        t = (v.t_us - self.t0) / 1e6
        for i in range(4):
            if d.degraded[i] and self.flag_t[i] is None:
                self.flag_t[i] = t
            err = abs(d.lam_hat[i] - self.lam[i])
            if err > 0.05:
                self.conv_t[i] = t + v.dt
            if t >= self.after:
                self.worst[i] = max(self.worst[i], err)


def hover_step(seed: int, motor: int = 1, lam: float = 0.5, watch_s: float = 3.0,
               params: dict | None = None) -> DiagWatch:
    """Step lambda_motor to lam in a 10 m hover; DiagWatch over watch_s [s] after it."""
    v = hover(seed, params=params)
    target = tuple(lam if i == motor - 1 else 1.0 for i in range(4))
    w = DiagWatch(v, target, after=1.5)
    assert v.set_fault(motor, lam) is None
    run(v, watch_s, w)
    w.vehicle = v
    return w


def loss_identified(seed: int, motor: int = 1, params: dict | None = None) -> float:
    """Complete loss in hover: sim time [s] until the estimator names the motor lost (its
    lam_hat confidently below the hover-with-yaw bound: mode 3's switch)."""
    v = hover(seed, params=params)
    est = v.controller.diag.est
    assert v.set_fault(motor, 0.0) is None
    return until(v, lambda v: est.lost_motor() == motor, 1.0)


def square_step(seed: int, motor: int = 3, lam: float = 0.7, at: float = 12.0):
    """Square mission (40 m legs) at 5 m/s; lambda_motor -> lam ``at`` [s] after the start.
    Returns (sim time after the step until |lam_hat - lam| <= 0.05 for good [s],
    [first flag times], speed at the step [m/s])."""
    v = vehicle(seed)
    state = {"w": None, "speed": 0.0}

    def each(v):
        w = state["w"]
        if w is None:
            if v.t_us >= at * 1e6:
                assert v.set_fault(motor, lam) is None
                state["speed"] = math.hypot(*v.state.v_ned[:2])
                state["w"] = DiagWatch(v, tuple(lam if i == motor - 1 else 1.0
                                                for i in range(4)))
        else:
            w(v)
    fly_mission(v, [(40.0, 0.0), (40.0, 40.0), (0.0, 40.0), (0.0, 0.0)], each=each)
    w = state["w"]
    return w.conv_t[motor - 1], w.flag_t, state["speed"]


def goto_aggressive(v: Vehicle, each=None, legs: int = 4, dist: float = 80.0) -> None:
    """Back-and-forth gotos at MPC_XY_VEL_MAX (DO_CHANGE_SPEED above the cruise speed)."""
    assert v.set_speed(v.params["MPC_XY_VEL_MAX"]).ok
    n0, e0, d0 = v.state.pos_ned
    for k in range(legs):
        n = n0 + (dist if k % 2 == 0 else 0.0)
        e = e0 + (dist / 2 if k % 4 < 2 else 0.0)
        assert v.goto(n, e, d0).ok
        t0 = v.t_us
        while math.hypot(v.state.pos_ned[0] - n, v.state.pos_ned[1] - e) > 1.0 or \
                math.hypot(*v.state.v_ned[:2]) > 0.3:
            run(v, 0.1, each)
            assert v.t_us - t0 < 60e6, "goto did not arrive"
    assert v.set_speed(-2.0).ok


def false_alarms(seed: int, minutes: float = 30.0):
    """Healthy motors through square missions, surveys and aggressive gotos until
    ``minutes`` of sim time: (number of isolation events, worst |lam_hat - 1|, sim s,
    covariance resets)."""
    v = vehicle(seed)
    worst = [0.0]

    def each(v):
        d = v.diagnosis
        if not d.held:
            e = max(abs(x - 1.0) for x in d.lam_hat)
            if e > worst[0]:
                worst[0] = e
    k = 0
    while v.t_us < minutes * 60e6:
        kind = k % 3
        if kind == 0:
            fly_mission(v, SQUARE[1:], each=each)
        elif kind == 1:
            fly_mission(v, survey(), each=each)
        else:
            goto_aggressive(v, each)
        k += 1
    events = [e for e in v.events if e.kind == "diagnosis"]
    return len(events), worst[0], v.t_us / 1e6, v.controller.diag.est.resets


def forward_step(seed: int, mode: int, motor: int = 1, lam: float = 0.5,
                 watch_s: float = 15.0):
    """Goto 300 m north at cruise (5 m/s) from a 10 m hover; lambda_motor -> lam once the
    vehicle flies steadily; over watch_s [s]: (altitude dip [m], cross-track error [m],
    heading error [deg], rotor-loss controller engaged)."""
    v = hover(seed, params={"CTL_FTC_MODE": mode})
    n0, e0, d0 = v.state.pos_ned
    yaw0 = v.state.euler[2]
    assert v.goto(n0 + 300.0, e0, d0).ok
    until(v, lambda v: v.state.pos_ned[0] > n0 + 40.0, 30.0)
    assert v.set_fault(motor, lam) is None
    out = {"dip": 0.0, "xt": 0.0, "hdg": 0.0, "ftc": False}

    def each(v):
        n, e, d = v.state.pos_ned
        out["dip"] = max(out["dip"], d - d0)
        out["xt"] = max(out["xt"], abs(e - e0))
        dy = (v.state.euler[2] - yaw0 + math.pi) % (2 * math.pi) - math.pi
        out["hdg"] = max(out["hdg"], abs(math.degrees(dy)))
        out["ftc"] = out["ftc"] or bool(v.controller.ftc_engaged_motor)
    run(v, watch_s, each)
    return out["dip"], out["xt"], out["hdg"], out["ftc"]
