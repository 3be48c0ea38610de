"""PX4's multicopter mission item set, flown in process (no sockets): the items MAVSDK and
QGC upload are accepted, the ones PX4 refuses are refused naming the item, whole-mission
rules (DO_JUMP targets, takeoff) keep the stored mission whole; DO_JUMP counts as PX4;
loiters, delays, ROI heading, DO_SET_HOME, DO_LAND_START; the QGC survey plan's photos."""
import math
import sys
from pathlib import Path

import pytest

from sitl.api import MissionItem, Mode
from sitl.mission import items as I
from sitl.mission import store as ms
from sitl.scenario.plan import load_plan
from tests.flight_helpers import kinds, make_vehicle, run_for, wait_until

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tools"))
import make_survey_plan  # noqa: E402

NAN = math.nan


def wp(v, seq, n, e, alt, cmd=16, hold=0.0, rad=0.0, yaw=NAN):
    lat, lon, _ = v.home.ned_to_lla(n, e, 0.0)
    return MissionItem(seq=seq, frame=6, command=cmd, param1=hold, param2=rad, param4=yaw,
                       x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=alt)


def do(seq, cmd, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, z=NAN):
    return MissionItem(seq=seq, frame=2, command=cmd, param1=p1, param2=p2, param3=p3,
                       param4=p4, x=x, z=z)


def test_px4_items_accepted_and_refused_items_named():
    v = make_vehicle()
    ok = [wp(v, 0, 0, 0, 10, cmd=22), do(1, I.DO_GIMBAL_MANAGER_CONFIGURE, -2, -2),
          do(2, I.DO_GIMBAL_MANAGER_PITCHYAW, -45, 0), wp(v, 3, 10, 0, 10),
          wp(v, 4, 10, 10, 10, cmd=I.NAV_LOITER_TIME, hold=2),
          wp(v, 5, 0, 10, 12, cmd=I.NAV_LOITER_TO_ALT),
          do(6, I.IMAGE_START_CAPTURE, 0, 0, 1), do(7, I.IMAGE_START_CAPTURE, 0, 1.5, 0),
          do(8, I.IMAGE_STOP_CAPTURE), do(9, I.VIDEO_START_CAPTURE), do(10, I.VIDEO_STOP_CAPTURE),
          do(11, I.DO_SET_CAM_TRIGG_DIST, 10, 0, 1), do(12, I.DO_SET_CAM_TRIGG_INTERVAL, 500),
          do(13, I.SET_CAMERA_MODE, 0, 0), do(14, I.SET_CAMERA_ZOOM, 1, 50),
          do(15, I.SET_CAMERA_FOCUS, 1, 50), do(16, I.DO_MOUNT_CONFIGURE, 2),
          do(17, I.DO_MOUNT_CONTROL, -30, 0, 10), do(18, I.DO_DIGICAM_CONTROL, x=1),
          do(19, I.DO_SET_SERVO, 1, 1700), do(20, I.DO_SET_ACTUATOR, 0.5, NAN, NAN, NAN),
          do(21, I.CONDITION_DELAY, 1), do(22, I.CONDITION_DISTANCE, 5),
          do(23, I.NAV_DELAY, 1, -1, -1, -1), do(24, I.DO_SET_HOME, 1),
          do(25, I.DO_SET_ROI_NONE), wp(v, 26, 5, 5, 0, cmd=I.DO_SET_ROI_LOCATION),
          do(27, I.DO_SET_ROI_WPNEXT_OFFSET), do(28, I.DO_LAND_START),
          wp(v, 29, 0, 0, 0, cmd=I.NAV_LAND), do(30, I.DO_JUMP, 3, 1),
          do(31, I.DO_CHANGE_SPEED, 1, 4, -1), do(32, I.NAV_RTL)]
    r = v.commander.mission_set(ok)
    assert r.ok, r.reason
    for cmd, frame in ((I.DO_VTOL_TRANSITION, 2), (I.NAV_VTOL_TAKEOFF, 6), (I.NAV_LOITER_TURNS, 6),
                       (82, 6), (I.DO_JUMP, 6 + 100)):
        it = MissionItem(seq=0, frame=frame, command=cmd, x=1, y=1, z=10.0, param1=1, param2=1)
        why = ms.check_item(it)
        assert why is not None, cmd
        if cmd != I.DO_JUMP:
            assert I.name_of(cmd) in why, why
    assert "VTOL" in ms.check_item(MissionItem(seq=3, frame=2, command=3000, param1=4))


@pytest.mark.parametrize("bad, field", [
    (lambda v: do(1, I.DO_JUMP, 7, 1), "param1"),            # DO_JUMP to a missing item
    (lambda v: do(1, I.DO_JUMP, 1, 1), "param1"),            # to itself
    (lambda v: do(1, I.DO_JUMP, NAN, 1), "param1"),
    (lambda v: do(1, I.DO_JUMP, 0, NAN), "param2"),
    (lambda v: do(1, I.DO_CHANGE_SPEED, 1, NAN), "param2"),
    (lambda v: do(1, I.DO_SET_CAM_TRIGG_DIST, NAN), "param1"),
    (lambda v: do(1, I.DO_SET_SERVO, 9, 1500), "param1"),
    (lambda v: wp(v, 1, 10, 0, NAN), "z"),
    (lambda v: wp(v, 1, 10, 0, 10, hold=-1), "param1"),
    (lambda v: wp(v, 1, 0, 0, 1.5, cmd=22), "z"),            # takeoff altitude too low
])
def test_bad_missions_refused_and_stored_mission_unchanged(bad, field):
    v = make_vehicle()
    c = v.commander
    good = [wp(v, 0, 0, 0, 10, cmd=22), wp(v, 1, 10, 0, 10)]
    assert c.mission_set(good).ok
    items = [wp(v, 0, 5, 0, 10), bad(v), wp(v, 2, 10, 0, 10)]
    r = c.mission_set(items)
    assert not r.ok and r.reason.field == field, (r.reason, getattr(r.reason, "field", None))
    assert "item 1" in r.reason
    assert c.mission_items == good


def _square(v, alt=10.0, repeat=3):
    pts = [(15.0, 0.0), (15.0, 15.0), (0.0, 15.0), (0.0, 0.0)]
    items = [wp(v, 0, 0, 0, alt, cmd=22)]
    items += [wp(v, 1 + i, n, e, alt) for i, (n, e) in enumerate(pts)]
    items.append(do(5, I.DO_JUMP, 1, repeat))
    items.append(do(6, I.NAV_RTL))
    return items


def test_do_jump_three_extra_laps_and_mission_current():
    v = make_vehicle()
    c = v.commander
    assert c.mission_set(_square(v)).ok
    run_for(v, 0.2)
    assert c.arm().ok and c.mission_start().ok
    currents = []

    def watch(v):
        if not currents or currents[-1] != c.mission_current:
            currents.append(c.mission_current)
    t = 0.0
    while c.armed or t < 5:
        run_for(v, 0.05, None)
        watch(v)
        t += 0.05
        assert t < 300, "mission did not finish"
    reached = [e.data["seq"] for e in kinds(v, "mission_item_reached")]
    jumps = [e.data for e in kinds(v, "mission_jump")]
    print("DO_JUMP x3: reached", reached, "MISSION_CURRENT", currents)
    corners = [s for s in reached if 1 <= s <= 4]
    assert corners == [1, 2, 3, 4] * 4        # the lap, then exactly three extra laps
    assert [j["count"] for j in jumps] == [1, 2, 3] and all(j["target"] == 1 for j in jumps)
    # MISSION_CURRENT: takeoff, the lap 4 times (after each lap it goes back to 1), RTL
    assert currents == [0] + [1, 2, 3, 4] * 4 + [6]
    n, e, _ = v.state.pos_ned
    assert math.hypot(n, e) < 1.0 and not c.armed


def test_loiter_time_delay_roi_heading_and_set_home():
    v = make_vehicle()
    c = v.commander
    items = [wp(v, 0, 0, 0, 10, cmd=22), wp(v, 1, 0, 30, 0, cmd=I.DO_SET_ROI_LOCATION),
             wp(v, 2, 20, 0, 10, cmd=I.NAV_LOITER_TIME, hold=4.0), do(3, I.NAV_DELAY, 3.0),
             do(4, I.DO_SET_HOME, 1), do(5, I.DO_SET_ROI_NONE), wp(v, 6, 20, 10, 10)]
    assert c.mission_set(items).ok
    run_for(v, 0.2)
    c.arm()
    c.mission_start()
    wait_until(v, lambda v: c.mission_current == 2 and math.hypot(
        v.state.pos_ned[0] - 20, v.state.pos_ned[1]) < 1.0, 40)
    t_arrive = v.t_us
    wait_until(v, lambda v: c.mission_current >= 3, 10)
    t_loiter = (v.t_us - t_arrive) / 1e6
    # heading points at the ROI (0, 30) from (20, 0)
    want = math.atan2(30 - v.state.pos_ned[1], 0 - v.state.pos_ned[0])
    assert abs(math.remainder(v.state.euler[2] - want, 2 * math.pi)) < 0.1
    t0 = v.t_us
    wait_until(v, lambda v: c.mission_current >= 4, 10)
    t_delay = (v.t_us - t0) / 1e6
    wait_until(v, lambda v: c.mission_state == ms.COMPLETE, 30)
    assert 3.0 < t_loiter < 5.0 and 2.9 < t_delay < 3.2, (t_loiter, t_delay)
    assert math.hypot(c.home_ned[0] - 20, c.home_ned[1]) < 1.0      # DO_SET_HOME here
    g = c.payload.gimbal
    assert g.roi is None


def test_land_start_jumps_to_the_landing_sequence():
    v = make_vehicle()
    c = v.commander
    items = [wp(v, 0, 0, 0, 10, cmd=22), wp(v, 1, 40, 0, 10), wp(v, 2, 40, 40, 10),
             do(3, I.DO_LAND_START), wp(v, 4, 10, 10, 10), wp(v, 5, 10, 10, 0, cmd=I.NAV_LAND)]
    assert c.mission_set(items).ok
    assert not c.mission_land_start().ok            # not in the air
    run_for(v, 0.2)
    c.arm()
    c.mission_start()
    wait_until(v, lambda v: c.mission_current == 1 and -v.state.pos_ned[2] > 8, 30)
    assert c.mission_land_start().ok
    assert c.mode == Mode.MISSION and c.mission_current == 4   # the marker is done at once
    wait_until(v, lambda v: not c.armed, 60)
    n, e, _ = v.state.pos_ned
    assert math.hypot(n - 10, e - 10) < 1.0
    assert 2 not in [e.data["seq"] for e in kinds(v, "mission_item_reached")]
    c2 = make_vehicle().commander
    assert not c2.mission_land_start().ok             # no DO_LAND_START in the mission


def test_survey_plan_photos_count_spacing_and_geotags():
    """configs/plans/survey.plan: 44 photos, each within 1 m of its planned spot, geotags
    equal to the ground truth at the shutter instant."""
    plan = load_plan(REPO / "configs" / "plans" / "survey.plan")
    assert make_survey_plan.build() is not None
    v = make_vehicle()
    c = v.commander
    assert c.mission_set(plan.mission).ok
    run_for(v, 0.2)
    c.arm()
    c.mission_start()
    truth = {}

    def keep(v):
        truth[v.t_us] = (v.state.lat_deg, v.state.lon_deg, v.state.alt_amsl)
    wait_until(v, lambda v: (keep(v) or True) and c.mission_current >= 26, 250)
    photos = c.payload.photos
    spots = make_survey_plan.planned_spots()
    err = [math.hypot(p.pos_ned[0] - n, p.pos_ned[1] - e) for p, (n, e) in zip(photos, spots)]
    print(f"survey: {len(photos)} photos (planned {len(spots)}), worst spot error "
          f"{max(err):.3f} m, mean {sum(err) / len(err):.3f} m")
    assert len(photos) == len(spots) == 44
    assert max(err) < 1.0
    for p in photos:
        lat, lon, alt = truth[p.t_us]
        n, e, d = v.home.lla_to_ned(p.lat_deg, p.lon_deg, p.alt_amsl)
        n2, e2, d2 = v.home.lla_to_ned(lat, lon, alt)
        assert math.dist((n, e, d), (n2, e2, d2)) < 1e-6
    assert [p.index for p in photos] == list(range(44))


def test_mission_servo_actuator_digicam_mount_items_run():
    v = make_vehicle()
    c = v.commander
    items = [wp(v, 0, 0, 0, 5, cmd=22), do(1, I.DO_SET_SERVO, 2, 1600),
             do(2, I.DO_SET_ACTUATOR, 0.2, NAN, NAN, NAN), do(3, I.DO_DIGICAM_CONTROL, x=1),
             do(4, I.DO_MOUNT_CONTROL, -45, 0, 10), do(5, I.DO_SET_CAM_TRIGG_INTERVAL, 1000),
             wp(v, 6, 10, 0, 5), do(7, I.DO_SET_CAM_TRIGG_INTERVAL, 0)]
    assert c.mission_set(items).ok
    run_for(v, 0.2)
    c.arm()
    c.mission_start()
    wait_until(v, lambda v: c.mission_state == ms.COMPLETE, 40)
    run_for(v, 1.0)
    pl = c.payload
    assert pl.outputs[2] == 1600 and pl.outputs[6] == 1600      # servo 2 -> ch 7, act 1 -> ch 11
    assert abs(math.degrees(pl.gimbal.pitch) + 45) < 1e-6
    trig = [p.trigger for p in pl.photos]
    assert trig[0] == "single" and trig.count("interval") >= 2
    t = [p.t_us for p in pl.photos if p.trigger == "interval"]
    assert all(b - a == 1_000_000 for a, b in zip(t, t[1:]))
    n = len(pl.photos)
    run_for(v, 3.0)
    assert len(pl.photos) == n                                   # interval stopped
