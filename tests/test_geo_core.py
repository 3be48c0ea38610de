"""Issue 11 in the core, no sockets: the fence store (validation, all or nothing, inside),
the breach monitor (timing, overshoot with GF_ACTION Hold, GF_PREDICT), arming outside
the fence, rally points for Return, Orbit (radius, speed, yaw, changes) and Follow Me
(distance on a curve, target lost -> hold). Figures are in sim time on the default
vehicle."""
import math

import pytest

from sitl.api import Mode
from sitl.mission.fence import FenceStore, inside_polygon, self_intersecting
from tests.flight_helpers import hover_at, kinds, make_vehicle, run_for, wait_until
from tests.geo_helpers import circle, polygon, rally, renumber, return_point

SQUARE = [(-20.0, -20.0), (30.0, -20.0), (30.0, 20.0), (-20.0, 20.0)]


# --- the store ------------------------------------------------------------------------
def test_geometry():
    assert inside_polygon(SQUARE, 0, 0) and not inside_polygon(SQUARE, 31, 0)
    assert not self_intersecting(SQUARE)
    assert self_intersecting([(0, 0), (10, 10), (10, 0), (0, 10)])     # a bow tie


def test_fence_store_all_or_nothing_and_inside():
    v = make_vehicle()
    f = FenceStore(v.home)
    good = renumber(polygon(v.home, SQUARE) + [circle(v.home, 0, 0, 5, inclusion=False),
                                                return_point(v.home, 0, 0)])
    assert f.replace(good) is None
    assert len(f.polygons) == 1 and len(f.circles) == 1 and f.return_point is not None
    assert f.inside(10, 10) and not f.inside(0, 0) and not f.inside(40, 0)
    bad_cases = {
        "vertices": (renumber(polygon(v.home, SQUARE[:2])), "param1"),
        "crosses itself": (renumber(polygon(v.home, [(0, 0), (10, 10), (10, 0), (0, 10)])),
                           "polygon"),
        "radius": ([circle(v.home, 0, 0, 0.0)], "param1"),
        "incomplete": (renumber(polygon(v.home, SQUARE, count=5)), "param1"),
    }
    for what, (items, field) in bad_cases.items():
        why = f.replace(items)
        assert why is not None and what in why and why.field == field, (what, why)
        assert "item " in why                         # names the item
        assert f.items == good                        # the stored fence is unchanged
    nan = renumber(polygon(v.home, SQUARE))
    nan[2].param1 = math.nan
    assert f.replace(nan).field == "param1" and f.items == good
    nan = [circle(v.home, 0, 0, 10)]
    nan[0].z = math.nan
    assert f.replace(nan).field == "z"
    assert f.replace([]) is None and not f.has_areas and f.inside(1e6, 1e6)


def test_rally_refusals_keep_the_stored_points():
    v = make_vehicle()
    c = v.commander
    assert c.rally_set([rally(v.home, 50, 0)]).ok
    stored = list(c.rally_items)
    far = rally(v.home, 0, 0)
    far.x = 95 * 10 ** 7                              # latitude out of range
    r = c.rally_set([rally(v.home, 10, 0), far])
    assert not r.ok and r.reason.field == "x" and "item 0" in r.reason
    high = rally(v.home, 0, 10, alt=20_000.0)
    assert c.rally_set([high]).reason.field == "z"
    assert c.rally_items == stored


# --- arming and breaches ----------------------------------------------------------------
def test_arming_refused_outside_an_inclusion_fence():
    v = make_vehicle()
    c = v.commander
    run_for(v, 0.2)
    assert c.fence_set(renumber(polygon(v.home, [(10, 10), (30, 10), (30, 30), (10, 30)]))).ok
    r = c.arm()
    assert not r.ok and r.reason == "Arming denied: vehicle outside geofence"
    assert not c.prearm_ok
    v.params.set("GF_ACTION", 0)                      # no action: no check (PX4)
    assert c.prearm_ok
    v.params.set("GF_ACTION", 2)
    assert c.fence_set(renumber(polygon(v.home, SQUARE))).ok
    assert c.arm().ok


def _cross(predict: int, action: int = 2):
    """Fly north at MPC_XY_CRUISE (5 m/s) at a fence 30 m north: (sim time of the crossing,
    of the breach action, the farthest point past the fence [m], vehicle)."""
    v = hover_at(10.0, params={"GF_PREDICT": predict, "GF_ACTION": action})
    c = v.commander
    assert c.fence_set(renumber(polygon(v.home, SQUARE))).ok
    assert c.goto(80, 0, -10).ok
    seen = {"cross": None, "act": None, "max": -1e9, "v": 0.0}
    n_fs = len(kinds(v, "failsafe"))

    def watch(v):
        n = v.state.pos_ned[0]
        if seen["cross"] is None and n > 30.0:
            seen["cross"] = v.t_us
            seen["v"] = v.state.v_ned[0]
        if seen["act"] is None and len(kinds(v, "failsafe")) > n_fs:
            seen["act"] = v.t_us
        seen["max"] = max(seen["max"], n - 30.0)
    run_for(v, 25.0, watch)
    return seen, v


def test_breach_acts_within_one_outer_period_of_the_crossing():
    seen, v = _cross(predict=0)
    assert seen["v"] > 4.8                           # crossing at cruise speed
    dt = (seen["act"] - seen["cross"]) * 1e-6
    assert 0.0 <= dt <= v.commander.dt + 1e-9 and dt < 0.1, dt
    assert v.commander.mode == Mode.HOLD
    assert kinds(v, "failsafe")[-1].text == "Geofence breached: failsafe Hold"
    st = v.commander.fence_status()
    assert st.breached and st.count == 1 and st.breach_type == 3
    assert v.geofence_status() == (True, True)


def test_hold_stops_short_of_the_fence_with_predict():
    seen, v = _cross(predict=1)
    assert seen["act"] < (seen["cross"] or 1 << 62)  # pre-emptive: before the crossing
    assert seen["max"] < 3.0, seen["max"]            # the bound at 5 m/s
    run_for(v, 3.0)
    assert v.commander.mode == Mode.HOLD
    assert math.hypot(*v.state.v_ned[:2]) < 0.2
    assert v.commander.fence_status().count == 1     # one breach per episode


def test_breach_action_return():
    seen, v = _cross(predict=0, action=3)
    assert v.commander.mode == Mode.RTL


# --- rally points ---------------------------------------------------------------------
def test_return_lands_at_the_closest_safe_point():
    v = hover_at(10.0, params={"RTL_RETURN_ALT": 15.0, "RTL_DESCEND_ALT": 10.0})
    c = v.commander
    assert c.rally_set(renumber([rally(v.home, 60, 0), rally(v.home, -80, 0)])).ok
    assert c.goto(45, 0, -10).ok
    wait_until(v, lambda v: abs(v.state.pos_ned[0] - 45) < 0.5, 30)
    assert c.rtl().ok
    wait_until(v, lambda v: not c.armed, 120)
    n, e, _ = v.state.pos_ned
    assert math.hypot(n - 60, e) < 1.0, (n, e)       # the rally point 15 m away, not home
    # nearer home than any rally point: home
    v = hover_at(10.0, params={"RTL_RETURN_ALT": 15.0, "RTL_DESCEND_ALT": 10.0})
    c = v.commander
    assert c.rally_set([rally(v.home, 60, 0)]).ok
    assert c.goto(20, 0, -10).ok
    wait_until(v, lambda v: abs(v.state.pos_ned[0] - 20) < 0.5, 30)
    assert c.rtl().ok
    wait_until(v, lambda v: not c.armed, 120)
    assert math.hypot(*v.state.pos_ned[:2]) < 1.0


# --- orbit ----------------------------------------------------------------------------
def _orbit_figures(v, centre, seconds):
    out = []
    run_for(v, seconds, lambda v: out.append(
        (math.hypot(v.state.pos_ned[0] - centre[0], v.state.pos_ned[1] - centre[1]),
         math.hypot(*v.state.v_ned[:2]), v.state.euler[2], v.state.pos_ned))
        if v.t_us % 20_000 == 0 else None)
    return out


def test_orbit_radius_speed_and_yaw():
    v = hover_at(10.0)
    c = v.commander
    centre = v.state.pos_ned[:2]
    assert c.orbit(15.0, 3.0, None, None, None).ok           # NaN centre: here
    assert c.mode == Mode.ORBIT
    wait_until(v, lambda v: not c.task.approach, 30)
    run_for(v, 2.0)                                          # up to speed
    lap = 2 * math.pi * 15.0 / 3.0
    fig = _orbit_figures(v, centre, lap)
    rms = math.sqrt(sum((r - 15.0) ** 2 for r, *_ in fig) / len(fig))
    assert rms < 0.5, rms
    assert all(abs(s - 3.0) < 0.2 for _, s, _, _ in fig)
    for r, s, yaw, (n, e, _) in fig[::25]:                   # front to the centre
        want = math.atan2(centre[1] - e, centre[0] - n)
        assert abs(math.remainder(yaw - want, 2 * math.pi)) < math.radians(5)
    rad, cn, ce, _ = c.orbit_status()
    assert rad == 15.0 and math.hypot(cn - centre[0], ce - centre[1]) < 1e-6
    # changed while orbiting: counter-clockwise, 20 m, 2 m/s, tangent heading
    assert c.orbit(-20.0, 2.0, 3, None, None).ok and c.mode == Mode.ORBIT
    run_for(v, 15.0)
    fig = _orbit_figures(v, centre, 10.0)
    assert all(abs(r - 20.0) < 0.6 for r, *_ in fig)
    assert all(abs(s - 2.0) < 0.2 for _, s, _, _ in fig)
    assert c.orbit_status()[0] == -20.0
    _, _, yaw, _ = fig[-1]
    vn, ve, _ = v.state.v_ned
    assert abs(math.remainder(yaw - math.atan2(ve, vn), 2 * math.pi)) < math.radians(8)


def test_orbit_refusals():
    v = make_vehicle()
    run_for(v, 0.2)
    assert not v.commander.orbit(15.0, 3.0, None, None, None).ok        # on the ground
    v = hover_at(5.0)
    c = v.commander
    for bad in ((0.5, None, None), (5000.0, None, None), (10.0, 0.0, None), (10.0, 1.0, 7),
                (math.nan, 1.0, None)):
        r = c.orbit(*bad, None, None)
        assert not r.ok and "Orbit denied" in r.reason, bad
    r = c.orbit(10.0, 1.0, None, None, -0.5)                 # 0.5 m above home
    assert not r.ok and "below" in r.reason
    assert c.mode == Mode.HOLD


# --- follow me ------------------------------------------------------------------------
def test_follow_me_distance_on_a_curve_and_target_lost():
    v = hover_at(10.0, params={"FLW_TGT_DST": 5.0, "FLW_TGT_HT": 10.0})
    c = v.commander
    R, V = 40.0, 2.0
    t0 = v.t_us

    def target(t):      # north at 2 m/s from 5 m ahead, curving right on a 40 m radius
        a = V * t / R
        return 5 + R * math.sin(a), 40 - R * math.cos(a), V * math.cos(a), V * math.sin(a)
    v.follow_target((5.0, 0.0, 0.0), None, None)
    assert c.set_mode(Mode.FOLLOW_TARGET).ok
    errs = []

    def step(v):
        t = (v.t_us - t0) * 1e-6
        tn, te, vn, ve = target(t)
        if v.t_us % 200_000 == 0:                     # FOLLOW_TARGET at 5 Hz, position only
            v.follow_target((tn, te, 0.0), None, None)
        if v.t_us % 100_000 == 0 and t > 5.0:
            n, e, d = v.state.pos_ned
            errs.append((abs(math.hypot(tn - n, te - e) - 5.0), d))
    run_for(v, 30.0, step)
    assert max(e for e, _ in errs) < 1.0, max(errs)
    assert all(abs(d + 10.0) < 0.3 for _, d in errs)
    # no more target: hold where it stops, still in Follow Target (PX4)
    run_for(v, 5.0)
    assert c.mode == Mode.FOLLOW_TARGET
    p = v.state.pos_ned
    run_for(v, 3.0)
    assert math.hypot(v.state.pos_ned[0] - p[0], v.state.pos_ned[1] - p[1]) < 0.2


@pytest.mark.parametrize("mode", [Mode.ORBIT, Mode.FOLLOW_TARGET])
def test_new_modes_need_the_air_and_are_not_armable(mode):
    v = make_vehicle()
    run_for(v, 0.2)
    r = v.commander.set_mode(mode)
    assert not r.ok and "not in the air" in r.reason


def test_max_distance_fence_keeps_working_alongside():
    # a polygon far larger than GF_MAX_HOR_DIST: the distance limit acts first
    v = hover_at(10.0, params={"GF_MAX_HOR_DIST": 15.0, "GF_PREDICT": 0})
    c = v.commander
    big = [(-200.0, -200.0), (200.0, -200.0), (200.0, 200.0), (-200.0, 200.0)]
    assert c.fence_set(renumber(polygon(v.home, big))).ok
    assert c.goto(40, 0, -10).ok
    wait_until(v, lambda v: any("Geofence horizontal" in e.text for e in kinds(v, "failsafe")),
               20)
    assert c.fence_status().count == 0 and v.geofence_status() == (True, True)
    # held at ~16 m: a polygon whose north edge is at 10 m breaches at once, on its own
    run_for(v, 3.0)
    assert 15.0 < v.state.pos_ned[0] < 20.0
    assert c.fence_set(renumber(polygon(v.home, [(-20, -20), (10, -20), (10, 20),
                                                 (-20, 20)]))).ok
    run_for(v, 0.05)
    assert c.fence_status().breached and c.fence_status().count == 1
    assert kinds(v, "failsafe")[-1].text == "Geofence breached: failsafe Hold"


def test_random_fence_and_rally_uploads_never_crash_nor_half_store():
    import random
    from sitl.api import MissionItem
    rnd = random.Random(11)
    v = make_vehicle()
    c = v.commander
    good = renumber(polygon(v.home, SQUARE))
    assert c.fence_set(good).ok and c.rally_set([rally(v.home, 5, 5)]).ok
    vals = [0.0, -1.0, 3.0, 4.0, 2.5, 1e9, math.nan, math.inf, -math.inf]
    for _ in range(150):
        items = []
        for seq in range(rnd.randint(1, 6)):
            it = rnd.choice(good + [circle(v.home, 0, 0, 10), rally(v.home, 1, 1),
                                    return_point(v.home, 0, 0)])
            it = MissionItem(**{**it.__dict__, "seq": seq})
            field = rnd.choice(["param1", "param2", "z", "x", "y", "frame", "command"])
            if field in ("x", "y"):
                setattr(it, field, rnd.choice([0, 91 * 10 ** 7, -181 * 10 ** 7, it.x]))
            elif field == "frame":
                it.frame = rnd.choice([0, 1, 3, 6, 99])
            elif field == "command":
                it.command = rnd.choice([16, 5000, 5001, 5003, 5004, 5100, 9999])
            else:
                setattr(it, field, rnd.choice(vals))
            items.append(it)
        before_f, before_r = list(c.fence_items), list(c.rally_items)
        r = c.fence_set(items)
        assert r.ok or (c.fence_items == before_f and r.reason.field)
        r = c.rally_set(items)
        assert r.ok or (c.rally_items == before_r and r.reason.field)
    run_for(v, 0.5)                                   # the tick still runs with what is stored
