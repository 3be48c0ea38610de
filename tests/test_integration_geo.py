"""Issue 11 against the real emulator process: MAVSDK's Geofence plugin (upload, download,
arming refused outside, a breach stopped by Hold), Action.do_orbit (radius and speed over
one lap, changed while orbiting), the FollowMe plugin (5 m behind a target on a curve),
MissionRaw's import of the shipped QGroundControl plans (configs/plans/) with their fence
and rally points, flown until the landing at the rally point; and the same exchanges
with pymavlink (`sitl.client`). Predicates wait in sim time."""
import asyncio
import math
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.follow_me import FollowMeAsync
from mavsdk.asyncio.plugins.geofence import GeofenceAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.plugins.action import ActionError, OrbitYawBehavior
from mavsdk.plugins.follow_me import Config as FollowConfig, FollowMeError, TargetLocation
from mavsdk.plugins.geofence import Circle, FenceType, GeofenceData, Point, Polygon
from mavsdk.plugins.telemetry import FlightMode

from sitl.client.link import LinkError
from sitl.client.vehicle import VehicleClient
from sitl.model.frames import Home
from tests.emulator import api_port, emulator, output
from tests.test_integration_mavsdk import Watch, connect, run

pytestmark = [pytest.mark.timeout(300), pytest.mark.slow]
PLANS = Path(__file__).resolve().parent.parent / "configs" / "plans"
HOME = Home(47.397742, 8.545594, 488.0)        # configs/default.yaml


def _pt(n, e) -> Point:
    lat, lon, _ = HOME.ned_to_lla(n, e, 0.0)
    return Point(lat, lon)


async def _takeoff(w, action, alt=10.0):
    await w.until(lambda: w.t_us > 0 and "position" in w.v, 10, "telemetry")
    # 20 Hz telemetry is plenty here; at 50 Hz a loaded machine's MAVSDK falls behind
    # ("a subscriber is not keeping up") and its positions arrive ever later
    for rate in (w.tel.set_rate_imu, w.tel.set_rate_position, w.tel.set_rate_position_velocity_ned,
                 w.tel.set_rate_attitude_euler, w.tel.set_rate_attitude_quaternion):
        await rate(20.0)
    await action.set_takeoff_altitude(alt)
    await action.arm()
    await action.takeoff()
    await w.until(lambda: w.v["flight_mode"] == FlightMode.HOLD and w.rel_alt() > alt - 0.3,
                  40, "takeoff")


def _speed(w) -> float:
    v = w.v["position_ned"].velocity
    return math.hypot(v.north_m_s, v.east_m_s)


# --- Orbit, Follow Me (MAVSDK) -------------------------------------------------------------
async def _orbit(instance: int, out: dict):
    m, system = await connect(instance)
    w = Watch(system)
    w.start()
    try:
        action = ActionAsync(system)
        await _takeoff(w, action)
        n0, e0, _ = w.ned()
        await action.do_orbit(15.0, 3.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER,
                              math.nan, math.nan, math.nan)
        await w.until(lambda: w.v["flight_mode"] == FlightMode.POSCTL, 5, "Orbit (POSCTL.ORBIT)")

        def radius():
            n, e, _ = w.ned()
            return math.hypot(n - n0, e - e0)
        await w.until(lambda: abs(radius() - 15.0) < 0.5 and _speed(w) > 2.9, 40, "on the circle")
        lap_end = w.t_us + 2 * math.pi * 15.0 / 3.0 * 1e6
        rs, vs = [], []
        while w.t_us < lap_end:
            rs.append(radius())
            vs.append(_speed(w))
            await asyncio.sleep(0.02)
        out["orbit_rms"] = math.sqrt(sum((r - 15.0) ** 2 for r in rs) / len(rs))
        out["orbit_speed"] = (min(vs), max(vs))
        assert out["orbit_rms"] < 0.5 and all(abs(v - 3.0) < 0.2 for v in vs), out
        # a change while orbiting: 20 m counter-clockwise at 2 m/s
        await action.do_orbit(-20.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TANGENT_TO_CIRCLE,
                              math.nan, math.nan, math.nan)
        await w.until(lambda: abs(radius() - 20.0) < 0.5 and abs(_speed(w) - 2.0) < 0.2, 40,
                      "the new circle")
    finally:
        w.stop()
        await m.__aexit__(None, None, None)


def test_mavsdk_orbit():
    out = {}
    with emulator(110, speed="4") as proc:
        try:
            run(_orbit(110, out))
        except BaseException:
            print(output(proc))
            raise
    print("measured:", out)


async def _follow(instance: int, out: dict):
    m, system = await connect(instance)
    w = Watch(system)
    w.start()
    try:
        action, follow = ActionAsync(system), FollowMeAsync(system)
        await _takeoff(w, action)
        # Follow Me: a target 5 m ahead, north at 2 m/s then curving right (R 40 m)
        await follow.set_config(FollowConfig(10.0, 5.0, 0.1, FollowConfig.FollowAltitudeMode.CONSTANT,
                                             5.0, 180.0))
        param = ParamAsync(system)
        assert await param.get_param_float("FLW_TGT_DST") == pytest.approx(5.0)
        await w.until(lambda: _speed(w) < 0.2, 20, "stopped")
        pn, pe, _ = w.ned()
        t0 = w.t_us     # the target starts moving when the first position is sent
        R, V = 40.0, 2.0

        def target(t):
            a = max(t, 0.0) * V / R
            return pn + 5 + R * math.sin(a), pe + R - R * math.cos(a)

        def send_target():
            tn, te = target((w.t_us - t0) * 1e-6)
            lat, lon, _ = HOME.ned_to_lla(tn, te, 0.0)
            return follow.set_target_location(TargetLocation(lat, lon, HOME.alt_amsl, 0, 0, 0))
        await follow.start()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.FOLLOW_ME, 5, "Follow Me")
        while True:            # NotActive until MAVSDK has seen the mode in a HEARTBEAT
            t0 = w.t_us
            try:
                await send_target()
                break
            except FollowMeError:
                await asyncio.sleep(0.05)
        errs = []
        t_end = t0 + 20e6
        while w.t_us < t_end:
            await send_target()
            t = (w.t_us - t0) * 1e-6
            if t > 5.0:
                tn, te = target(t)
                n, e, _ = w.ned()
                errs.append(abs(math.hypot(tn - n, te - e) - 5.0))
            await asyncio.sleep(0.05)
        out["follow_err"] = max(errs)
        assert errs and out["follow_err"] < 1.0, out
        # the target stops (MAVSDK repeats its last position at 1 Hz): the vehicle stops
        # behind it (losing the target, the core test: it holds)
        await w.sleep_sim(6.0)
        assert w.v["flight_mode"] == FlightMode.FOLLOW_ME and _speed(w) < 0.3
        await follow.stop()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.HOLD, 5, "Hold")
    finally:
        w.stop()
        await m.__aexit__(None, None, None)


def test_mavsdk_follow_me():
    # --speed 1: the target is sent in wall time, and its latency counts as a lag
    out = {}
    with emulator(114, speed="1") as proc:
        try:
            run(_follow(114, out))
        except BaseException:
            print(output(proc))
            raise
    print("measured:", out)


# --- Geofence (MAVSDK) ----------------------------------------------------------------------
async def _geofence(instance: int, out: dict):
    m, system = await connect(instance)
    w = Watch(system)
    w.start()
    try:
        action, fence, param = ActionAsync(system), GeofenceAsync(system), ParamAsync(system)
        await w.until(lambda: w.t_us > 0 and "position" in w.v, 10, "telemetry")
        # a fence that leaves home out: arming refused, with the reason
        await fence.upload_geofence(GeofenceData(
            [Polygon([_pt(50, 50), _pt(80, 50), _pt(80, 80), _pt(50, 80)], FenceType.INCLUSION)],
            []))
        with pytest.raises(ActionError):
            await action.arm()
        await w.until(lambda: any("outside geofence" in t for t in w.texts), 3, "the reason")
        # the real fence: 30 m north, 20 m east, a no-go circle
        square = [_pt(-20, -20), _pt(30, -20), _pt(30, 20), _pt(-20, 20)]
        data = GeofenceData([Polygon(square, FenceType.INCLUSION)],
                            [Circle(_pt(-10, -10), 4.0, FenceType.EXCLUSION)])
        await fence.upload_geofence(data)
        down = await fence.download_geofence()
        assert len(down.polygons) == 1 and len(down.polygons[0].points) == 4
        assert down.circles[0].radius == pytest.approx(4.0)
        assert down.polygons[0].points[1].latitude_deg == pytest.approx(square[1].latitude_deg,
                                                                        abs=1e-7)
        await _takeoff(w, action)
        # north at 5 m/s towards 80 m: GF_PREDICT (default) stops it at the fence
        lat, lon, _ = HOME.ned_to_lla(80, 0, 0.0)
        await action.goto_location(lat, lon, HOME.alt_amsl + 10.0, 0.0)
        far, fast = -1e9, 0.0
        t_end = w.t_us + 20e6
        while w.t_us < t_end:
            far, fast = max(far, w.ned()[0]), max(fast, _speed(w))
            await asyncio.sleep(0.02)
        out["past_fence_predict_m"] = far - 30.0
        assert fast > 4.8 and far - 30.0 < 3.0, (fast, far)
        assert any("Geofence" in t and "Hold" in t for t in w.texts)
        assert w.v["flight_mode"] == FlightMode.HOLD and _speed(w) < 0.2
        # without prediction, from home east: the breach at the crossing, then Hold
        lat, lon, _ = HOME.ned_to_lla(0, 0, 0.0)
        await action.goto_location(lat, lon, HOME.alt_amsl + 10.0, 90.0)
        await w.until(lambda: math.hypot(*w.ned()[:2]) < 0.5 and _speed(w) < 0.2, 30, "home")
        await param.set_param_int("GF_PREDICT", 0)
        n_texts = len(w.texts)
        lat, lon, _ = HOME.ned_to_lla(0, 80, 0.0)
        await action.goto_location(lat, lon, HOME.alt_amsl + 10.0, 90.0)
        t_cross = t_text = None
        t_end = w.t_us + 20e6
        far = -1e9
        while w.t_us < t_end:
            e = w.ned()[1]
            far = max(far, e)
            if t_cross is None and e > 20.0:
                t_cross = w.t_us
            if t_text is None and any("Geofence breached" in t for t in w.texts[n_texts:]):
                t_text = w.t_us
            await asyncio.sleep(0.01)
        out["past_fence_no_predict_m"] = far - 20.0
        out["text_after_crossing_s"] = (t_text - t_cross) * 1e-6
        assert -0.1 < out["text_after_crossing_s"] < 0.5, out     # as seen through the link
        assert _speed(w) < 0.2
        await fence.clear_geofence()
        assert (await fence.download_geofence()).polygons == []
    finally:
        w.stop()
        await m.__aexit__(None, None, None)


def test_mavsdk_geofence():
    out = {}
    with emulator(111, speed="4") as proc:
        try:
            run(_geofence(111, out))
        except BaseException:
            print(output(proc))
            raise
    print("measured:", out)


# --- QGroundControl plans (MAVSDK MissionRaw) ------------------------------------------------
async def _plans(instance: int, out: dict):
    m, system = await connect(instance)
    w = Watch(system)
    w.start()
    try:
        raw, action = MissionRawAsync(system), ActionAsync(system)
        await w.until(lambda: w.t_us > 0 and "position" in w.v, 10, "telemetry")
        fenced = await raw.import_qgroundcontrol_mission(str(PLANS / "fenced.plan"))
        assert len(fenced.geofence_items) == 5 and not fenced.rally_items
        await raw.upload_geofence(fenced.geofence_items)
        assert len(await raw.download_geofence()) == 5
        # the fenced plan flies inside its fence (and round its no-go circle): no breach
        await raw.upload_mission(fenced.mission_items)
        await action.arm()
        await raw.start_mission()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.MISSION and w.v["in_air"], 20,
                      "in the air in Mission")
        await w.until(lambda: not w.v["armed"], 300, "the fenced plan flown")
        assert not any("Geofence" in t for t in w.texts), w.texts
        assert math.hypot(*w.ned()[:2]) < 1.5              # its Return: home (no rally points)
        plan = await raw.import_qgroundcontrol_mission(str(PLANS / "rally.plan"))
        assert len(plan.rally_items) == 2
        await raw.upload_mission(plan.mission_items)
        await raw.upload_rally_points(plan.rally_items)
        down = await raw.download_rallypoints()
        assert [(d.x, d.y) for d in down] == [(r.x, r.y) for r in plan.rally_items]
        await GeofenceAsync(system).clear_geofence()     # no fence for the rally flight
        assert await raw.download_geofence() == []
        await action.arm()
        await raw.start_mission()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.MISSION and w.v["in_air"], 20,
                      "in the air in Mission")
        # the plan ends in NAV_RETURN_TO_LAUNCH (flown in Mission, as PX4): to the rally point
        await w.until(lambda: not w.v["armed"], 240, "landing and disarm")
        r0 = plan.rally_items[0]
        rn, re, _ = HOME.lla_to_ned(r0.x * 1e-7, r0.y * 1e-7, HOME.alt_amsl)
        n, e, _ = w.ned()
        out["rally_landing_error_m"] = math.hypot(n - rn, e - re)
        assert out["rally_landing_error_m"] < 1.5, (n, e, rn, re)
    finally:
        w.stop()
        await m.__aexit__(None, None, None)


def test_mavsdk_qgc_plans_with_fence_and_rally_points():
    out = {}
    with emulator(112, speed="10") as proc:
        try:
            run(_plans(112, out))
        except BaseException:
            print(output(proc))
            raise
    print("measured:", out)


# --- pymavlink (sitl.client) ---------------------------------------------------------------
def _fence_dicts(ne, command=5001):
    out = []
    for n, e in ne:
        lat, lon, _ = HOME.ned_to_lla(n, e, 0.0)
        out.append({"frame": 6, "command": command, "p1": float(len(ne)), "p4": 0.0,
                    "x": round(lat * 1e7), "y": round(lon * 1e7), "z": 0.0})
    return out


def test_pymavlink_fence_rally_orbit_follow():
    inst = 113
    with emulator(inst, speed="5") as proc:
        c = VehicleClient(api_port(inst), 1 + inst)
        try:
            c.connect()
            with pytest.raises(LinkError, match="MISSION_ACK type 5"):   # MAV_MISSION_INVALID
                c.upload_mission(_fence_dicts([(0, 0), (10, 10), (10, 0), (0, 10)]),
                                 mission_type=1)
            c.wait(lambda: any("crosses itself" in t for _, _, t in c.texts), 2, "the reason")
            c.upload_mission(_fence_dicts([(-50, -50), (50, -50), (50, 50), (-50, 50)]),
                             mission_type=1)
            lat, lon, _ = HOME.ned_to_lla(30, 0, 0.0)
            c.upload_mission([{"frame": 6, "command": 5100, "x": round(lat * 1e7),
                               "y": round(lon * 1e7), "z": 10.0}], mission_type=2)
            c.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 8.0)
            c.arm()
            c.wait(lambda: c.mode == "HOLD" and -c.last["LOCAL_POSITION_NED"].z > 7.5, 40,
                   "takeoff")
            c.command(mav.MAV_CMD_DO_ORBIT, 10.0, 2.0, 0, math.nan, math.nan, math.nan,
                      math.nan)
            c.wait(lambda: c.mode == "ORBIT" and "ORBIT_EXECUTION_STATUS" in c.last, 5,
                   "orbiting")
            assert c.last["ORBIT_EXECUTION_STATUS"].radius == 10.0
            # FOLLOW_TARGET (position only) 45 m north: the vehicle follows, 8 m short of it
            lat, lon, _ = HOME.ned_to_lla(45, 0, 0.0)
            t_end, k = c.t + 60.0, 0
            while c.t < t_end and not (k > 2 and c.last["LOCAL_POSITION_NED"].x > 30.0):
                c.conn.mav.follow_target_send(k, 1, round(lat * 1e7), round(lon * 1e7),
                                              HOME.alt_amsl, [0] * 3, [0] * 3, [1, 0, 0, 0],
                                              [0] * 3, [0] * 3, 0)
                if k == 2:
                    c.set_mode("FOLLOW_TARGET")
                k += 1
                c.sleep(0.5)                       # [s sim] FOLLOW_TARGET at 2 Hz sim
            assert c.mode == "FOLLOW_TARGET" and c.last["LOCAL_POSITION_NED"].x > 30.0
            # Return goes to the rally point (30 m north: closer than home) and lands there
            c.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH)
            c.wait(lambda: not c.armed, 150, "landed at the rally point")
            p = c.last["LOCAL_POSITION_NED"]
            assert math.hypot(p.x - 30.0, p.y) < 1.5, (p.x, p.y)
        except BaseException:
            print(output(proc))
            raise
        finally:
            c.close()
