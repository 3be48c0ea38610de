"""The emulator as a real process, flown with the native `mavsdk` package (asyncio API)
exactly as a user script would. Predicates wait in SIM time (HIGHRES_IMU time stamps via
Telemetry.imu), with a wall-clock cap."""
import asyncio
import math
import time

import pytest

from tests.emulator import api_port, emulator, output

# mavsdk is a test dependency (pyproject): a missing install must fail, not skip
from mavsdk import ComponentType, Configuration  # noqa: E402
from mavsdk.asyncio import Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.failure import FailureAsync  # noqa: E402
from mavsdk.asyncio.plugins.manual_control import ManualControlAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission import MissionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.failure import FailureError, FailureResult, FailureType, FailureUnit  # noqa: E402
from mavsdk.plugins.param import ParamError  # noqa: E402
from mavsdk.plugins.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk.plugins.offboard import PositionNedYaw  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402

pytestmark = pytest.mark.timeout(300)


class Watch:
    """Latest telemetry values, updated by background subscriptions."""

    def __init__(self, system):
        self.tel = TelemetryAsync(system)
        self.t_us = 0
        self.v: dict[str, object] = {}
        self.texts: list[str] = []
        self.tasks: list[asyncio.Task] = []

    def start(self):
        async def follow(name, gen, fn=None):
            async for x in gen:
                if fn:
                    fn(x)
                self.v[name] = x
        t = self.tel
        subs = [("imu", t.subscribe_imu(), lambda x: setattr(self, "t_us", x.timestamp_us)),
                ("position", t.subscribe_position(), None),
                ("armed", t.subscribe_armed(), None),
                ("in_air", t.subscribe_in_air(), None),
                ("flight_mode", t.subscribe_flight_mode(), None),
                ("position_ned", t.subscribe_position_velocity_ned(), None),
                ("heading", t.subscribe_heading(), None),
                ("text", t.subscribe_status_text(), lambda x: self.texts.append(x.text))]
        self.tasks = [asyncio.ensure_future(follow(n, g, f)) for n, g, f in subs]

    def stop(self):
        for t in self.tasks:
            t.cancel()

    async def until(self, pred, sim_s: float, what: str, wall_s: float | None = None):
        t_end = self.t_us + sim_s * 1e6
        wall_end = time.monotonic() + (wall_s or max(15.0, sim_s))
        while True:
            try:
                if pred():
                    return
            except KeyError:
                pass
            if (self.t_us and self.t_us > t_end) or time.monotonic() > wall_end:
                raise AssertionError(f"timeout ({sim_s} s sim) waiting for {what}; "
                                     f"values {self._brief()}; texts {self.texts[-6:]}")
            await asyncio.sleep(0.02)

    async def sleep_sim(self, s: float):
        t_end = self.t_us + s * 1e6
        await self.until(lambda: self.t_us >= t_end, s + 2, "sim time")

    def _brief(self):
        return {k: str(v)[:80] for k, v in self.v.items() if k != "imu"}

    def rel_alt(self) -> float:
        return self.v["position"].relative_altitude_m

    def ned(self):
        p = self.v["position_ned"].position
        return p.north_m, p.east_m, p.down_m


async def connect(instance: int):
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await m.__aenter__()
    await m.add_any_connection(f"udpin://0.0.0.0:{api_port(instance)}")
    system = await m.first_autopilot(timeout_s=20)
    assert system is not None, "no autopilot discovered"
    return m, system


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 280))


async def _flight(instance: int):
    m, system = await connect(instance)
    w = Watch(system)
    w.start()
    try:
        action, param = ActionAsync(system), ParamAsync(system)
        mission, failure = MissionAsync(system), FailureAsync(system)
        await w.until(lambda: w.t_us > 0 and "position" in w.v, 5, "telemetry")
        # health all ok (gyro, accel, mag, local/global position, home, armable)
        ok = False
        async for h in w.tel.subscribe_health_all_ok():
            ok = h
            if ok:
                break
        assert ok
        h = await w.tel.health()
        assert h.is_home_position_ok and h.is_global_position_ok and h.is_armable
        # every parameter
        allp = await param.get_all_params()
        names = {p.name for p in allp.float_params} | {p.name for p in allp.int_params}
        assert {"MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "SIM_MOT1_LAMBDA", "SYS_FAILURE_EN",
                "SYS_AUTOSTART"} <= names
        assert len(allp.float_params) + len(allp.int_params) > 20
        assert await param.get_param_int("SYS_FAILURE_EN") == 1
        await param.set_param_float("MIS_TAKEOFF_ALT", 4.0)
        assert await param.get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(4.0)
        # arm, take off, goto
        await action.arm()
        await action.takeoff()
        await w.until(lambda: w.v["in_air"] and w.rel_alt() > 3.6, 30, "takeoff")
        await w.until(lambda: w.v["flight_mode"] == FlightMode.HOLD, 20, "hold after takeoff")
        home = await w.tel.home()
        lat = home.latitude_deg + 15 / 111_132.0
        await action.goto_location(lat, home.longitude_deg, home.absolute_altitude_m + 8, 90)
        await w.until(lambda: abs(w.ned()[0] - 15) < 0.6 and abs(w.ned()[2] + 8) < 0.5, 40,
                      "goto")
        await w.until(lambda: abs(w.v["heading"].heading_deg - 90) < 5, 10, "heading")
        # lambda 0.7 holds altitude; 1.7 is refused
        await param.set_param_float("SIM_MOT1_LAMBDA", 0.7)
        assert await param.get_param_float("SIM_MOT1_LAMBDA") == pytest.approx(0.7)
        await w.sleep_sim(2)
        alts = []
        t_end = w.t_us + 5e6
        while w.t_us < t_end:
            alts.append(w.rel_alt())
            await asyncio.sleep(0.02)
        assert max(abs(a - 8) for a in alts) < 0.5, (min(alts), max(alts))
        with pytest.raises(ParamError):
            await param.set_param_float("SIM_MOT1_LAMBDA", 1.7)
        assert await param.get_param_float("SIM_MOT1_LAMBDA") == pytest.approx(0.7)
        await param.set_param_float("SIM_MOT1_LAMBDA", 1.0)
        # mission: upload, download, start, complete
        d = 1 / 111_132.0
        items = [MissionItem(home.latitude_deg + dn, home.longitude_deg + de, 8.0, 4.0, True,
                             math.nan, math.nan, None, 0.0, math.nan, 1.0, math.nan, math.nan,
                             None)
                 for dn, de in ((10 * d, 0), (10 * d, 12 * d), (0, 0))]
        await mission.upload_mission(MissionPlan(items))
        down = await mission.download_mission()
        assert len(down.mission_items) == 3
        for a, b in zip(down.mission_items, items):
            assert a.latitude_deg == pytest.approx(b.latitude_deg, abs=1e-7)
            assert a.longitude_deg == pytest.approx(b.longitude_deg, abs=1e-7)
            assert a.relative_altitude_m == pytest.approx(8.0)
        await mission.start_mission()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.MISSION, 5, "mission mode")
        done = False
        t_end = w.t_us + 90e6
        while not done and w.t_us < t_end:
            done = await mission.is_mission_finished()
            await asyncio.sleep(0.1)
        assert done, w.texts[-5:]
        # a motor failure (motor 3 off, then back), then RTL, land, auto-disarm
        await failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 3)
        await w.until(lambda: any("motor 3" in t.lower() for t in w.texts), 3, "fault text")
        await failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OK, 3)
        assert await param.get_param_float("SIM_MOT3_LAMBDA") == 1.0
        await w.until(lambda: w.rel_alt() > 3, 10, "recovered from the motor blip")
        with pytest.raises(FailureError) as e:
            # not a failure PX4 implements (GPS OFF is: tests/test_integration_failures.py)
            await failure.inject(FailureUnit.SENSOR_GPS, FailureType.GARBAGE, 0)
        assert e.value.result == FailureResult.UNSUPPORTED
        await action.return_to_launch()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.RETURN_TO_LAUNCH, 5, "RTL")
        await w.until(lambda: not w.v["armed"], 120, "land and auto-disarm")
        n, e, _ = w.ned()
        assert math.hypot(n, e) < 1.5
        assert not w.v["in_air"]
    finally:
        w.stop()
        await m.__aexit__(None, None, None)


def test_mavsdk_flight():
    with emulator(2, speed="10") as proc:
        try:
            run(_flight(2))
        except BaseException:
            print(output(proc))
            raise


async def _offboard_and_sticks(instance: int):
    m, system = await connect(instance)
    w = Watch(system)
    w.start()
    try:
        action, offboard = ActionAsync(system), OffboardAsync(system)
        manual = ManualControlAsync(system)
        await w.until(lambda: w.t_us > 0 and "position" in w.v, 5, "telemetry")
        await action.arm()
        await action.takeoff()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.HOLD and w.rel_alt() > 2.2, 30,
                      "takeoff")
        # no setpoints yet: MAVSDK refuses to start (and the vehicle would too)
        with pytest.raises(Exception):
            await offboard.start()
        await offboard.set_position_ned(PositionNedYaw(5.0, 0.0, -4.0, 0.0))
        await offboard.start()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.OFFBOARD, 5, "offboard")
        await w.until(lambda: abs(w.ned()[0] - 5) < 0.5 and abs(w.ned()[2] + 4) < 0.5, 30,
                      "offboard position")
        await offboard.stop()
        await w.until(lambda: w.v["flight_mode"] != FlightMode.OFFBOARD, 5, "offboard stopped")
        # virtual joystick (MANUAL_CONTROL) into POSCTL, centred sticks hold position
        for _ in range(20):
            await manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
            await asyncio.sleep(0.02)
        await manual.start_position_control()
        await w.until(lambda: w.v["flight_mode"] == FlightMode.POSCTL, 5, "posctl")
        z0 = w.ned()[2]
        t_end = w.t_us + 3e6
        while w.t_us < t_end:
            await manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
            await asyncio.sleep(0.05)
        assert abs(w.ned()[2] - z0) < 0.5
        await action.land()
        await w.until(lambda: not w.v["armed"], 60, "land and auto-disarm")
    finally:
        w.stop()
        await m.__aexit__(None, None, None)


def test_mavsdk_offboard_and_manual_control():
    with emulator(4, speed="5") as proc:
        try:
            run(_offboard_and_sticks(4))
        except BaseException:
            print(output(proc))
            raise
