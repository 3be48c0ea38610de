"""Message builders: vehicle state -> one pymavlink message each (see streams.TABLE).
Builders read the vehicle through `sitl.api.VehicleView` (``n.vehicle``) and only encode:
the sensor messages carry the vehicle's sensor samples, the state messages its estimates
(ground truth unless ``sensors.noise_on_state``). A sample is taken per message built.

Units at the boundary: MAVLink's (degE7, mm, cm/s, cdeg, mV, cA, hPa). Time fields are the
vehicle's sim time since its start (time_boot_ms, time_usec). Motor i = output channel i
(SERVO_OUTPUT_RAW servo{i}_raw, ACTUATOR_OUTPUT_STATUS actuator[i-1]), PWM 1000..2000 us
linear in commanded thrust f_cmd / f_max, 900 us when disarmed (PX4's PWM_MAIN_DIS).
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from sitl.api import Mode
from sitl.mavlink import world
from sitl.sensors.world import rotate_ned_to_frd

S = mav  # shorter
SENSORS = (S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | S.MAV_SYS_STATUS_SENSOR_3D_MAG | S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | S.MAV_SYS_STATUS_SENSOR_GPS | S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
           | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION
           | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
           | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | S.MAV_SYS_STATUS_AHRS
           | S.MAV_SYS_STATUS_SENSOR_BATTERY | S.MAV_SYS_STATUS_PREARM_CHECK)
CAPABILITIES = (S.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | S.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | S.MAV_PROTOCOL_CAPABILITY_MISSION_INT | S.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | S.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | S.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | S.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | S.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | S.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION | S.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | S.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | S.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255   # reported as PX4 v1.15.0 (release)
PWM_DISARMED, PWM_MIN, PWM_MAX = 900, 1000, 2000
UINT16_MAX = 65535
INT16_MAX = 32767


def _cdeg(yaw: float) -> int:
    d = math.degrees(yaw) % 360.0
    return int(d * 100) % 36000


def _ms(n) -> int:
    return (n.vehicle.t_us // 1000) & 0xFFFFFFFF


def heartbeat(n):
    v = n.vehicle
    armed = bool(v.armed)
    base = S.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (S.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    status = S.MAV_STATE_ACTIVE if armed else S.MAV_STATE_STANDBY
    if v.crashed:
        status = S.MAV_STATE_EMERGENCY  # crash detected: down until re-armed
    return S.MAVLink_heartbeat_message(int(v.params["MAV_TYPE"]),
                                       S.MAV_AUTOPILOT_PX4, base, v.mode.value, status, 3)


def sys_status(n):
    v = n.vehicle
    health = SENSORS
    if any(lam < 1.0 for lam in v.state.lam):
        health &= ~S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    if not v.prearm_ok:
        health &= ~S.MAV_SYS_STATUS_PREARM_CHECK
    health &= ~world.unhealthy_bits(v)      # injected sensor / system failures
    present = SENSORS
    fence_on, breached = v.geofence_status()
    if fence_on:
        present |= S.MAV_SYS_STATUS_GEOFENCE
    # Healthy unless breached, also when no fence is set: MAVProxy announces "fence breach"
    # whenever the health bit is clear, present or not.
    if not breached:
        health |= S.MAV_SYS_STATUS_GEOFENCE
    b = v.battery_reading()
    volt, cur, rem = b.voltage, b.current, b.remaining
    # a 16-cell pack (BAT1_N_CELLS allows it) is over the 65.5 V a uint16 mV can carry
    return S.MAVLink_sys_status_message(
        present, present, health, 200,
        min(int(volt * 1000), UINT16_MAX - 1) if volt >= 0 else UINT16_MAX,
        min(int(cur * 100), INT16_MAX) if cur >= 0 else -1, int(round(rem * 100)) if rem >= 0 else -1,
        0, 0, 0, 0, 0, 0)


def extended_sys_state(n):
    ls = int(n.vehicle.landed_state)
    return S.MAVLink_extended_sys_state_message(S.MAV_VTOL_STATE_UNDEFINED, ls)


# The streams at 10 Hz and more: ``<name>_args(n)`` gives the message's constructor
# arguments (the stream table frames them without building a message object).
def attitude_args(n):
    e, _q, w = n.vehicle.sensors.attitude()
    return (_ms(n), e[0], e[1], e[2], w[0], w[1], w[2])


def attitude_quaternion_args(n):
    _e, q, w = n.vehicle.sensors.attitude()
    return (_ms(n), q[0], q[1], q[2], q[3], w[0], w[1], w[2], (1.0, 0.0, 0.0, 0.0))


def _home_alt(n) -> float:
    """Home altitude AMSL [m] (home is where the vehicle was last armed; `vehicle.home`
    is the local frame's origin)."""
    return n.vehicle.home.alt_amsl - n.vehicle.home_ned[2]


def global_position_int_args(n):
    lat, lon, alt, _pos, vel = n.vehicle.sensors.nav()
    home_alt = _home_alt(n)
    yaw = n.vehicle.sensors.attitude()[0][2]
    return (_ms(n), int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
            int(round((alt - home_alt) * 1000)), int(round(vel[0] * 100)),
            int(round(vel[1] * 100)), int(round(vel[2] * 100)), _cdeg(yaw))


def local_position_ned_args(n):
    _la, _lo, _al, p, v = n.vehicle.sensors.nav()
    return (_ms(n), p[0], p[1], p[2], v[0], v[1], v[2])


def gps_raw_int(n):
    g = n.vehicle.sensors.gps()
    fix, sats = world.gps_fix(n.vehicle, g)
    lat, lon, alt, vel = g.lat_deg, g.lon_deg, g.alt_amsl, g.v_ned
    gs = math.hypot(vel[0], vel[1])
    cog = _cdeg(math.atan2(vel[1], vel[0])) if gs > 0.2 else UINT16_MAX
    return S.MAVLink_gps_raw_int_message(
        g.t_us, fix, int(round(lat * 1e7)), int(round(lon * 1e7)),
        int(round(alt * 1000)), _dop(g.hdop) if sats else UINT16_MAX,
        _dop(g.vdop) if sats else UINT16_MAX, int(gs * 100), cog, sats,
        int(round((alt + 47.0) * 1000)), int(g.h_acc * 1000), int(g.v_acc * 1000),
        int(g.vel_acc * 1000), 0, 0)


def _dop(d: float) -> int:
    """A dilution of precision as GPS_RAW_INT eph/epv carry it (x 100, uint16)."""
    return min(UINT16_MAX - 1, int(round(d * 100)))


def home_position(n):
    v = n.vehicle
    hn, he, hd = v.home_ned
    lat, lon, alt = v.home.ned_to_lla(hn, he, hd)
    return S.MAVLink_home_position_message(
        int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)), hn, he, hd,
        [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, v.t_us)


def battery_status(n):
    volt, cur, rem, mah, energy_j, t_rem, charge = n.vehicle.battery_reading()
    cells = [UINT16_MAX] * 10
    cells[0] = min(int(volt * 1000), UINT16_MAX - 1)  # PX4: whole pack in voltages[0]
    return S.MAVLink_battery_status_message(
        0, S.MAV_BATTERY_FUNCTION_ALL, S.MAV_BATTERY_TYPE_LIPO, INT16_MAX, cells,
        min(int(cur * 100), INT16_MAX), int(mah), int(energy_j / 100.0), int(round(rem * 100)),
        int(t_rem), charge, [0, 0, 0, 0], 0, 0)


def vfr_hud_args(n):
    v = n.vehicle
    _la, _lo, alt, _p, vel = v.sensors.nav()
    st = v.state
    gs = math.hypot(vel[0], vel[1])
    hdg = int(math.degrees(v.sensors.attitude()[0][2]) % 360.0) % 360
    f_max = v.f_max
    thr = int(round(100.0 * sum(st.f_cmd) / (4.0 * f_max))) if f_max > 0 else 0
    return (gs, gs, hdg, max(0, min(100, thr)), alt, -vel[2])


def _pwm(n) -> list[int]:
    if not n.vehicle.armed:
        return [PWM_DISARMED] * 4
    f_max = n.vehicle.f_max
    out = []
    for f in n.vehicle.state.f_cmd:
        frac = f / f_max if f_max > 0 else 0.0
        frac = 0.0 if frac < 0.0 else (1.0 if frac > 1.0 else frac)
        out.append(int(round(PWM_MIN + (PWM_MAX - PWM_MIN) * frac)))
    return out


def servo_output_raw_args(n):
    p = _pwm(n)
    o = n.vehicle.payload.outputs     # channels 5..16: DO_SET_SERVO / DO_SET_ACTUATOR
    return (n.vehicle.t_us & 0xFFFFFFFF, 0, p[0], p[1], p[2], p[3], *o)


_ZEROS28 = [0.0] * 28


def actuator_output_status_args(n):
    p = _pwm(n)
    return (n.vehicle.t_us, 4, [float(x) for x in p] + _ZEROS28)


def highres_imu_args(n):
    t_us, a, g, m, alt, hpa = n.vehicle.sensors.imu()
    return (t_us, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2], hpa,
            0.0, alt, 25.0, world.imu_fields(n.vehicle), 0)


def scaled_pressure(n):
    b = n.vehicle.sensors.baro()
    return S.MAVLink_scaled_pressure_message(_ms(n), b.pressure_hpa, 0.0, 2500, 0)


def altitude(n):
    _la, _lo, alt, pos, _v = n.vehicle.sensors.nav()
    rel = alt - _home_alt(n)
    return S.MAVLink_altitude_message(n.vehicle.t_us, alt, alt, -pos[2], rel, math.nan, math.nan)


def odometry(n):
    """Local NED pose, body FRD velocity and rates (PX4's ODOMETRY convention)."""
    _la, _lo, _al, p, v = n.vehicle.sensors.nav()
    _e, q, w = n.vehicle.sensors.attitude()
    vb = rotate_ned_to_frd(q, v)
    nan21 = [math.nan] * 21
    return S.MAVLink_odometry_message(
        n.vehicle.t_us, S.MAV_FRAME_LOCAL_NED, S.MAV_FRAME_BODY_FRD, p[0], p[1], p[2],
        list(q), vb[0], vb[1], vb[2], w[0], w[1], w[2], nan21, nan21, 0,
        S.MAV_ESTIMATOR_TYPE_NAIVE, 100)


def mission_current(n):
    v = n.vehicle
    total = len(v.mission_items)
    mode = 1 if v.mode == Mode.MISSION else 0
    return S.MAVLink_mission_current_message(int(v.mission_current), total,
                                             int(v.mission_state), mode)


def system_time(n):
    return S.MAVLink_system_time_message(n.epoch_us + n.vehicle.t_us, _ms(n))


def autopilot_version(n):
    uid = 0x5349544C00000000 | (n.sysid & 0xFFFF)  # "SITL" + sysid: stable per instance
    return S.MAVLink_autopilot_version_message(
        CAPABILITIES, SW_VERSION, 0, 0, 1, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011, uid,
        [0] * 18)
