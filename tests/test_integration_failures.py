"""Failure injection against the real emulator process (issue 13): the native `mavsdk`
Failure plugin (GPS off in Hold at 20 m -> dead reckoning, then PX4's descend and a
landing without a crash; mag off -> health says so), and pymavlink (GPS WRONG 20 m in
GPS_RAW_INT, MAVLink signal off -> data-link loss, timed failure ends in sim time; truth
wind in the CSV and WIND_COV). Waits in sim time."""
import asyncio
import csv
import math
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from tests.emulator import api_port, emulator, output
from tests.mavlink_client import Client
from tests.test_integration_mavsdk import Watch, connect, run

from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.failure import FailureAsync  # noqa: E402
from mavsdk.plugins.failure import FailureType, FailureUnit  # noqa: E402
from mavsdk.plugins.telemetry import FixType, FlightMode  # noqa: E402

pytestmark = [pytest.mark.timeout(300), pytest.mark.slow]
MAVSDK_INSTANCE, PYMAVLINK_INSTANCE = 138, 139


async def _gps_off_flight(instance: int):
    m, system = await connect(instance)
    w = Watch(system)
    w.start()
    try:
        action, failure = ActionAsync(system), FailureAsync(system)
        gps = {}

        async def follow_gps():
            async for g in w.tel.subscribe_gps_info():
                gps["fix"] = g.fix_type
        task = asyncio.ensure_future(follow_gps())
        await w.until(lambda: w.t_us > 0 and "position" in w.v, 5, "telemetry")
        await action.set_takeoff_altitude(20.0)
        await action.arm()
        await action.takeoff()
        await w.until(lambda: w.rel_alt() > 19.0 and w.v["flight_mode"] == FlightMode.HOLD,
                      40, "takeoff to 20 m, Hold")
        # mag off: MAVSDK's health reads the SYS_STATUS bit; then back on
        await failure.inject(FailureUnit.SENSOR_MAG, FailureType.OFF, 0)
        await w.until(lambda: any("Compass failure injected" in t for t in w.texts), 3, "text")
        async for h in w.tel.subscribe_health():
            if not h.is_magnetometer_calibration_ok:
                break
        await failure.inject(FailureUnit.SENSOR_MAG, FailureType.OK, 0)
        # GPS off in Hold
        t0 = w.t_us
        await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        await w.until(lambda: gps.get("fix") == FixType.NO_GPS, 3, "GPS_RAW_INT no GPS")
        await w.until(lambda: any("dead reckoning" in t for t in w.texts), 3, "GPS lost text")
        await w.until(lambda: w.v["flight_mode"] == FlightMode.LAND, 10, "descend (Land)")
        assert w.t_us - t0 >= 5.5e6      # EKF2_NOAID_TOUT 5 s + COM_POS_FS_DELAY 1 s
        await w.until(lambda: not w.v["in_air"], 60, "landed")
        assert not any("crash" in t.lower() for t in w.texts), w.texts[-8:]
        task.cancel()
    finally:
        w.stop()
        await m.__aexit__(None, None, None)


def test_mavsdk_failure_plugin_gps_off_in_hold_lands_and_mag_off_is_unhealthy():
    with emulator(MAVSDK_INSTANCE, speed="10") as proc:
        try:
            run(_gps_off_flight(MAVSDK_INSTANCE))
        except BaseException:
            print(output(proc))
            raise


def test_pymavlink_gps_wrong_mavlink_signal_and_wind(tmp_path):
    inst = PYMAVLINK_INSTANCE
    with emulator(inst, speed="10", log_dir=str(tmp_path)) as proc:
        c = Client(api_port(inst), 1 + inst)
        try:
            c.heartbeat()
            c.wait(lambda: "GPS_RAW_INT" in c.last, 10, wall_s=20, what="GPS_RAW_INT")
            lat0 = c.last["GPS_RAW_INT"].lat
            # GPS WRONG, 20 m, for 2 s of sim time
            assert c.command(mav.MAV_CMD_INJECT_FAILURE, 4, 4, 0, 20.0, 2.0) == \
                mav.MAV_RESULT_ACCEPTED
            c.wait(lambda: abs(c.last["GPS_RAW_INT"].lat - lat0) * 1e-7 * 111_200 > 15, 2,
                   what="GPS 20 m off")
            c.wait(lambda: abs(c.last["GPS_RAW_INT"].lat - lat0) * 1e-7 * 111_200 < 3, 3,
                   what="GPS WRONG ends after 2 s sim")
            # bad input: one ACK each, nothing changes
            for p in ((4, 3, 0), (4, 1, 2), (math.nan, 1, 0)):
                assert c.command(mav.MAV_CMD_INJECT_FAILURE, *p) in (
                    mav.MAV_RESULT_UNSUPPORTED, mav.MAV_RESULT_DENIED)
            assert c.last["SYS_STATUS"].onboard_control_sensors_health & 32
            # wind: a GCS sets it in flight; out of range refused with the echo
            c.mav.param_set_send(1 + inst, 1, b"SIM_WIND_SPD", 6.0, mav.MAV_PARAM_TYPE_REAL32)
            echo = c.wait_msg("PARAM_VALUE", lambda m: m.param_id == "SIM_WIND_SPD", sim_s=2)
            assert echo.param_value == pytest.approx(6.0)
            n = len(c.log)
            c.mav.param_set_send(1 + inst, 1, b"SIM_WIND_SPD", 80.0, mav.MAV_PARAM_TYPE_REAL32)
            c.wait(lambda: any(m.get_type() == "PARAM_VALUE" and m.param_id == "SIM_WIND_SPD"
                               for m in c.log[n:]), 2, what="the echo")
            echo = [m for m in c.log[n:] if m.get_type() == "PARAM_VALUE"][-1]
            assert echo.param_value == pytest.approx(6.0)     # refused: the value in use
            c.wait(lambda: "WIND_COV" in c.last, 3, what="WIND_COV")
            # MAVLink signal off: the vehicle stops hearing (no ACK), then clears by duration
            assert c.command(mav.MAV_CMD_INJECT_FAILURE, 105, 1, 0, 0, 3.0) == \
                mav.MAV_RESULT_ACCEPTED
            c.mav.command_long_send(1 + inst, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                    1, 0, 0, 0, 0, 0, 0)
            c.sleep_sim(1.0)
            assert not c.armed()
            c.sleep_sim(2.5)
            assert c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
        except BaseException:
            print(output(proc))
            raise
        finally:
            c.close()
    rows = list(csv.DictReader(open(next(Path(tmp_path).rglob("sysid*.csv")))))
    assert float(rows[-1]["wind_e"]) == pytest.approx(0.0, abs=1e-9)
    assert float(rows[-1]["wind_n"]) == pytest.approx(-6.0)     # from the north (DIR 0)
