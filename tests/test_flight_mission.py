"""Missions as MAVSDK uploads them (MISSION_ITEM_INT, frame 6, lat/lon degE7, relative
altitude): a 3-waypoint square flown from the ground, then DO_CHANGE_SPEED and RTL."""
import math

from sitl.mission import store as ms
from sitl.api import MissionItem, Mode
from tests.flight_helpers import kinds, make_vehicle, run_for, wait_until


def wp(v, seq, n, e, alt, cmd=16, hold=0.0, rad=0.0):
    lat, lon, _ = v.home.ned_to_lla(n, e, 0.0)
    return MissionItem(seq=seq, frame=6, command=cmd, param1=hold, param2=rad,
                       param4=math.nan, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=alt)


def test_three_waypoint_square():
    v = make_vehicle()
    c = v.commander
    pts = [(20.0, 0.0), (20.0, 20.0), (0.0, 20.0)]
    items = [wp(v, i, n, e, 10.0, hold=1.0 if i == 1 else 0.0) for i, (n, e) in enumerate(pts)]
    assert c.mission_set(items).ok
    assert c.mission_state == ms.NOT_STARTED
    run_for(v, 0.2)
    assert c.arm().ok
    assert c.mission_start().ok and c.mode == Mode.MISSION
    reached = {}

    def watch(v):
        for e in kinds(v, "mission_item_reached"):
            if e.data["seq"] not in reached:
                n, e_, d = v.state.pos_ned
                tn, te = pts[e.data["seq"]]
                reached[e.data["seq"]] = (math.hypot(n - tn, e_ - te), abs(d + 10.0))
    t = 0.0
    while c.mission_state != ms.COMPLETE:
        run_for(v, 0.1, watch)
        t += 0.1
        assert t < 90.0, "mission did not complete"
    watch(v)
    rad = v.params["NAV_ACC_RAD"]
    print("mission: reached", {k: (round(a, 2), round(b, 2)) for k, (a, b) in reached.items()},
          f"in {t:.1f} s")
    assert sorted(reached) == [0, 1, 2]
    for seq, (dh, dv) in reached.items():
        assert dh <= rad + 0.05 and dv <= v.params["NAV_MC_ALT_RAD"]
    assert c.mission_current == 2 and kinds(v, "mission_complete")
    # PX4 stays in Mission and loiters at the end
    run_for(v, 5.0)
    n, e, d = v.state.pos_ned
    assert c.mode == Mode.MISSION and math.hypot(n - 0.0, e - 20.0) < 1.5 and abs(d + 10) < 0.5


def test_mission_speed_change_and_rtl_lands_at_home():
    v = make_vehicle({"RTL_RETURN_ALT": 15.0})
    c = v.commander
    speed = MissionItem(seq=1, frame=2, command=178, param1=1.0, param2=2.0, z=math.nan)
    items = [wp(v, 0, 0.0, 0.0, 5.0, cmd=22), speed, wp(v, 2, 15.0, 0.0, 5.0),
             MissionItem(seq=3, frame=2, command=20)]
    assert c.mission_set(items).ok
    run_for(v, 0.2)
    c.arm()
    c.mission_start()
    vmax = []
    wait_until(v, lambda v: c.mission_current >= 2, 30.0)
    wait_until(v, lambda v: (vmax.append(math.hypot(*v.state.v_ned[:2])) or c.mission_current >= 3), 40.0)
    assert [e.data["seq"] for e in kinds(v, "mission_item_reached")] == [0, 1, 2]
    assert max(vmax) < 2.3           # DO_CHANGE_SPEED 2 m/s honoured
    wait_until(v, lambda v: c.mission_state == ms.COMPLETE, 80.0)
    wait_until(v, lambda v: not c.armed, 5.0)
    n, e, _ = v.state.pos_ned
    assert math.hypot(n, e) < 1.0 and v.model.on_ground


def test_mission_check_refuses_unsupported():
    v = make_vehicle()
    c = v.commander
    assert c.mission_check(MissionItem(seq=0, frame=6, command=82, x=1, y=1)) is not None
    assert "frame" in c.mission_check(MissionItem(seq=0, frame=1, command=16, x=1, y=1))
    r = c.mission_set([MissionItem(seq=0, frame=6, command=18, x=1, y=1, z=5.0)])
    assert not r.ok and "NAV_LOITER_TURNS" in r.reason
    assert c.mission_state == ms.NO_MISSION
    r = c.set_mode(Mode.MISSION)
    assert not r.ok and "mission" in r.reason
