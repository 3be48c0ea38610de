"""Absurd but finite offboard setpoints with the real emulator (issue 15, defect 8):
body rates of 1e38 are flown at MC_YAWRATE_MAX, an acceleration of 1e30 m/s^2 up climbs
at most MPC_Z_VEL_MAX_UP, a velocity of 1e30 m/s at most MPC_XY_VEL_MAX. Instance 158.
A unit test of the limits (no sockets) too."""
import math
import time

import pytest

from pymavlink.dialects.v20 import common as mav
from sitl.control.offboard_limits import limit_accel, limit_velocity
from tests.emulator import emulator, output
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(180)
INST = 158
ACC_ONLY = 0b110000111111      # POSITION_TARGET_TYPEMASK: only afx, afy, afz used
VEL_ONLY = 0b110111000111      # only vx, vy, vz used
RATES_THRUST = 128             # ATTITUDE_TARGET_TYPEMASK: the attitude ignored


class Lim:
    xy_vel_max, v_up_max, v_dn_max = 12.0, 3.0, 1.5
    acc_hor_max, acc_up, acc_dn = 5.0, 4.0, 3.0


def test_limits_unit():
    assert limit_velocity((1e30, 0.0, -1e30), Lim) == (12.0, 0.0, -3.0)
    vx, vy, vz = limit_velocity((1e30, 1e30, math.nan), Lim)
    assert math.isclose(math.hypot(vx, vy), 12.0) and math.isnan(vz)
    assert limit_accel((math.nan, math.nan, -1e30), (0.0, 0.0, 0.0), Lim)[2] == -4.0
    assert limit_accel((math.nan, math.nan, -1e30), (0.0, 0.0, -3.0), Lim)[2] == 0.0
    ax, ay, _ = limit_accel((1e30, 0.0, 0.0), (12.0, 0.0, 0.0), Lim)
    assert ax == 0.0 and ay == 0.0


def test_absurd_setpoints_are_limited_as_px4():
    with emulator(INST, "--no-log", speed="2") as proc:
        c = Client(INST)
        sp = {"fn": None}
        last = [0.0]

        def pump():   # the setpoint stream, 20 Hz of wall time, as MAVSDK sends it
            now = time.monotonic()
            if sp["fn"] is not None and now - last[0] >= 0.05:
                last[0] = now
                sp["fn"]()
        c.link.watch(on_pump=pump)
        try:
            c.connect()
            c.takeoff(10.0)
            m = c.conn.mav
            sp["fn"] = lambda: m.set_position_target_local_ned_send(
                0, c.sysid, 1, mav.MAV_FRAME_LOCAL_NED, ACC_ONLY, 0, 0, 0, 0, 0, 0,
                0.0, 0.0, -1e30, 0, 0)
            c.sleep(0.5)
            c.set_mode("OFFBOARD")
            z0, t0, climb = c.pos[2], c.t, [0.0]

            def track_climb():
                climb[0] = max(climb[0], -c.vel[2])
                return c.t >= t0 + 8.0
            c.wait(track_climb, 20.0, "8 s of accel-only climb")
            assert climb[0] < 3.0 + 0.5, climb           # MPC_Z_VEL_MAX_UP
            assert z0 - c.pos[2] < 3.0 * 8.0, (z0, c.pos)  # was 233 m
            sp["fn"] = lambda: m.set_position_target_local_ned_send(
                0, c.sysid, 1, mav.MAV_FRAME_LOCAL_NED, VEL_ONLY, 0, 0, 0, 1e30, 0.0, 0.0,
                0, 0, 0, 0, 0)
            t0, speed = c.t, [0.0]

            def track_speed():
                speed[0] = max(speed[0], math.hypot(c.vel[0], c.vel[1]))
                return c.t >= t0 + 6.0
            c.wait(track_speed, 20.0, "6 s of a 1e30 m/s velocity")
            assert 8.0 < speed[0] < 12.0 + 0.8, speed     # MPC_XY_VEL_MAX
            hover = 0.5 * 9.81 / (4 * 2.4525)
            sp["fn"] = lambda: m.set_attitude_target_send(
                0, c.sysid, 1, RATES_THRUST, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 1e38, hover)
            t0, rate = c.t, [0.0]

            def track_rate():
                rate[0] = max(rate[0], abs(c.last["ATTITUDE"].yawspeed))
                return c.t >= t0 + 3.0
            c.wait(track_rate, 20.0, "3 s of a 1e38 rad/s yaw rate")
            assert 2.5 < rate[0] < math.radians(200.0) * 1.1, rate   # MC_YAWRATE_MAX
            assert c.armed, output(proc)
        finally:
            c.close()
