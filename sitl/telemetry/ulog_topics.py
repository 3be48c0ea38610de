"""The topics the ULog carries: PX4's names, fields and meanings, at PX4-like rates, each
built from `sitl.api.VehicleView` only (plus ``sitl_truth`` and ``sitl_motor_diagnosis``,
the emulator's own).

`TABLE` rows are ``(Topic, rate_hz, build)``: rate 0 = on change (the logger writes it
when ``build`` returns a new value, and once at the start of a file); ``build(v, s)``
returns the flat field values (``v`` the vehicle view, ``s`` the `Sampler`'s state:
time, previous samples). Rates divide `BASE_HZ` (the logger's one sampler).

Rates, as PX4's default logger profile (logged_topics.cpp: intervals in ms, for real
vehicles; SITL logs a few at full rate for replay): vehicle_rates_setpoint 50 Hz (PX4
20 ms); vehicle_attitude, vehicle_attitude_setpoint 25 Hz (PX4 50 ms);
vehicle_angular_velocity 25 Hz (PX4 20 ms); vehicle_local_position, actuator_motors,
sensor_combined 25 Hz (PX4 100 ms, 100 ms, full rate); sitl_truth 25 Hz (the truth CSV
has it at 100 Hz); vehicle_local_position_setpoint,
vehicle_global_position, actuator_outputs, failure_detector_status 10 Hz (PX4 100, 200,
100, 100 ms); trajectory_setpoint, battery_status, vehicle_gps_position 5 Hz (PX4 200,
200, 100 ms; 5 Hz is the GPS's own rate, GPS_RAW_INT's); manual_control_setpoint at most
5 Hz, when sticks arrive; vehicle_status, vehicle_land_detected, home_position on change
(compared at 10 Hz; status and land detector also at 1 Hz, as PX4 republishes them);
vehicle_command on each command. Every rate divides `BASE_HZ`; the 25 Hz cap of the
costlier topics keeps the logger under 5 % of the emulator's CPU (tools/bench_ulog.py).

Frames and units are PX4's: local NED [m, m/s, m/s^2], body FRD [rad/s], quaternions
(w, x, y, z) FRD -> NED, lat/lon [deg], altitudes AMSL [m]. One deviation from PX4's
types: vehicle_local_position x, y, z are double (PX4: float32, 1e-6 m only within 8 m of
home) so that they hold the ground truth to 1e-6 m anywhere; tools read fields by name.
"""
from __future__ import annotations

import math

from sitl.api import LandedState, Mode, VehicleView
from sitl.telemetry.ulog import Topic

BASE_HZ = 50       # the logger's one sampler [Hz sim]: every rate divides it
NAN = math.nan
# PX4 vehicle_status.nav_state (NAVIGATION_STATE_*) of each mode
NAV_STATE = {Mode.MANUAL: 0, Mode.ALTCTL: 1, Mode.POSCTL: 2, Mode.MISSION: 3, Mode.HOLD: 4,
             Mode.RTL: 5, Mode.OFFBOARD: 14, Mode.STABILIZED: 15, Mode.TAKEOFF: 17,
             Mode.LAND: 18}
ARMING_DISARMED, ARMING_ARMED = 1, 2
PWM_DISARMED, PWM_MIN, PWM_MAX = 900, 1000, 2000   # as SERVO_OUTPUT_RAW (mavlink.telemetry)
_NAN8 = (NAN,) * 8
_Z12 = (0.0,) * 12


class Sampler:
    """Per-file state the builders share: ``t`` [us] of this sample, ``dt_s`` [s] since
    the previous sample of the topic that asks, ``epoch0_us`` [us] Unix time at sim time
    0 (GPS UTC time), previous angular velocity (its derivative)."""

    def __init__(self, epoch0_us: int):
        self.t = 0
        self.epoch0_us = epoch0_us
        self.w_prev: tuple | None = None
        self.w_prev_t = 0
        self.home_ned: tuple | None = None
        self.home: tuple = ()
        self.origin: tuple | None = None    # (lat, lon [deg], alt [m]) of the local origin
        self.fd_bits = 0        # the failure detector's bits, as last sampled
        self.mav_type = 2       # MAV_TYPE (vehicle_status.system_type)


def _f(name: str, *fields: str) -> Topic:
    """Topic from "type name" strings (timestamp first, added here)."""
    return Topic(name, [("uint64_t", "timestamp")] + [tuple(x.split()) for x in fields])


# --- builders ----------------------------------------------------------------------------

def _attitude(v: VehicleView, s: Sampler):
    q = v.sensors.attitude()[1]
    return (s.t, s.t) + q + (0.0, 0.0, 0.0, 0.0, 0)


def _angular_velocity(v: VehicleView, s: Sampler):
    w = v.sensors.attitude()[2]
    p = s.w_prev
    if p is None or s.t <= s.w_prev_t:
        d = (0.0, 0.0, 0.0)
    else:
        k = 1e6 / (s.t - s.w_prev_t)
        d = ((w[0] - p[0]) * k, (w[1] - p[1]) * k, (w[2] - p[2]) * k)
    s.w_prev, s.w_prev_t = w, s.t
    return (s.t, s.t) + w + d


def _body_z(q) -> tuple[float, float, float]:
    """Body z axis (down) in NED of quaternion q (w, x, y, z) FRD -> NED."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def _attitude_setpoint(v: VehicleView, s: Sampler):
    q, thrust = v.attitude_setpoint
    f_all = 4.0 * v.f_max
    return (s.t, 0.0) + q + (0.0, 0.0, -thrust / f_all if f_all > 0 else 0.0)


def _rates_setpoint(v: VehicleView, s: Sampler):
    r = v.rates_setpoint
    f_all = 4.0 * v.f_max
    thrust = v.attitude_setpoint[1]
    return (s.t,) + r + (0.0, 0.0, -thrust / f_all if f_all > 0 else 0.0, False)


def _accel_ned(st) -> tuple[float, float, float]:
    """Kinematic acceleration [m/s^2] NED: the specific force rotated to NED, plus g."""
    w, x, y, z = st.q_frd_ned
    a0, a1, a2 = st.accel_frd
    n = ((1 - 2 * (y * y + z * z)) * a0 + 2 * (x * y - w * z) * a1 + 2 * (x * z + w * y) * a2)
    e = (2 * (x * y + w * z) * a0 + (1 - 2 * (x * x + z * z)) * a1 + 2 * (y * z - w * x) * a2)
    d = (2 * (x * z - w * y) * a0 + 2 * (y * z + w * x) * a1 + (1 - 2 * (x * x + y * y)) * a2)
    return (n, e, d + 9.80665)


def _local_position(v: VehicleView, s: Sampler):
    _la, _lo, _alt, (x, y, z), (vx, vy, vz) = v.sensors.nav()
    st = v.state
    o = s.origin
    if o is None:     # the local frame never moves
        h = v.home
        o = s.origin = h.ned_to_lla(0.0, 0.0, 0.0)[:2] + (h.alt_amsl,)
    ax, ay, az = _accel_ned(st)
    t = s.t
    return (t, t, True, True, True, True, x, y, z, vx, vy, vz, vz, ax, ay, az, st.euler[2],
            True, True, 0, o[0], o[1], o[2], -z, True, 0.5, 0.8)


def _local_position_setpoint(v: VehicleView, s: Sampler):
    tr = v.trajectory_setpoint
    vel, acc = v.position_control_output
    q, thrust = v.attitude_setpoint
    f_all = 4.0 * v.f_max
    k = -thrust / f_all if f_all > 0 else 0.0
    bz = _body_z(q)
    return ((s.t,) + tr[:3] + vel + acc + (bz[0] * k, bz[1] * k, bz[2] * k) + tr[9:11])


def _trajectory_setpoint(v: VehicleView, s: Sampler):
    tr = v.trajectory_setpoint
    return (s.t,) + tr[:9] + (NAN, NAN, NAN) + tr[9:11]


def _global_position(v: VehicleView, s: Sampler):
    lat, lon, alt, _p, _v = v.sensors.nav()
    return (s.t, s.t, lat, lon, alt, alt, 0.0, 0, 0, 0.5, 0.8, v.home.alt_amsl, True, False)


def _sensor_combined(v: VehicleView, s: Sampler):
    _t, a, g, _m, _alt, _hpa = v.sensors.imu()
    return (s.t,) + g + (10000, 0) + a + (10000, 0, 0, 1, 1)


def _gps(v: VehicleView, s: Sampler):
    g = v.sensors.gps()
    vn, ve, vd = g.v_ned
    return (s.t, g.t_us, 1, g.lat_deg, g.lon_deg, g.alt_amsl, g.alt_amsl, g.vel_acc,
            g.fix_type, g.h_acc, g.v_acc, g.hdop, g.vdop, math.hypot(vn, ve), vn, ve, vd,
            math.atan2(ve, vn), True, s.epoch0_us + s.t, g.satellites)


def _status(v: VehicleView, s: Sampler):
    armed = v.armed
    nav = NAV_STATE.get(v.mode, 0)
    return (s.t, v.armed_time_us if armed else 0, ARMING_ARMED if armed else ARMING_DISARMED,
            nav, nav, s.fd_bits, 1, 1, bool(v.crashed), s.mav_type, v.sysid, 1,
            bool(v.prearm_ok))


def _land_detected(v: VehicleView, s: Sampler):
    ls = v.landed_state
    landed = ls == LandedState.ON_GROUND
    ground = bool(v.state.on_ground)
    return (s.t, False, ground, landed or ground, landed, False, ls == LandedState.LANDING,
            landed, landed)


def _battery(v: VehicleView, s: Sampler):
    b = v.battery_reading()
    return (s.t, True, b.voltage, b.current, b.current, b.consumed_mah, b.remaining,
            b.time_remaining if b.time_remaining > 0 else NAN, NAN, 4, max(0, b.charge_state - 1), 0)


def _actuator_motors(v: VehicleView, s: Sampler):
    if not v.armed:
        return (s.t, s.t, 0) + _NAN8 + (NAN, NAN, NAN, NAN)
    fm = v.f_max
    c = tuple(f / fm for f in v.state.f_cmd) if fm > 0 else (0.0,) * 4
    return (s.t, s.t, 0) + c + _NAN8


def _actuator_outputs(v: VehicleView, s: Sampler):
    fm = v.f_max
    if not v.armed or fm <= 0:
        return (s.t, 4) + (float(PWM_DISARMED),) * 4 + _Z12
    a, b, c, d = v.state.f_cmd
    k = (PWM_MAX - PWM_MIN) / fm
    lo, hi = float(PWM_MIN), float(PWM_MAX)
    return (s.t, 4, min(hi, max(lo, lo + a * k)), min(hi, max(lo, lo + b * k)),
            min(hi, max(lo, lo + c * k)), min(hi, max(lo, lo + d * k))) + _Z12


def _fd_flags(v: VehicleView) -> tuple[int, bool, bool, int]:
    """(failure_detector_status bits, roll, pitch, motor mask): attitude beyond FD_FAIL_R /
    FD_FAIL_P, motors the diagnosis isolates or the rotor-loss mode flies without."""
    p = v.params
    roll, pitch, _ = v.state.euler
    fr = abs(roll) > math.radians(p["FD_FAIL_R"])
    fp = abs(pitch) > math.radians(p["FD_FAIL_P"])
    mask = 0
    d = v.diagnosis
    if d is not None:
        for i, bad in enumerate(d.degraded):
            if bad:
                mask |= 1 << i
    m = v.ftc_motor
    if m:
        mask |= 1 << (m - 1)
    bits = (1 if fr else 0) | (2 if fp else 0) | (64 if mask else 0)
    return bits, fr, fp, mask


def _failure_detector(v: VehicleView, s: Sampler):
    bits, fr, fp, mask = _fd_flags(v)
    s.fd_bits = bits      # vehicle_status.failure_detector_status
    return (s.t, fr, fp, False, False, False, False, False, mask != 0, 0.0, mask)


def _manual(v: VehicleView, s: Sampler):
    roll, pitch, yaw, thr, t_in = v.sticks
    if t_in < 0:
        return None    # no sticks ever: PX4 publishes nothing
    return (t_in, t_in, True, 2, roll, pitch, yaw, thr, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            False, 0)


def _home(v: VehicleView, s: Sampler):
    ned = v.home_ned
    if ned != s.home_ned:   # a new home: its heading is the vehicle's now (as PX4 at arming)
        lat, lon, alt = v.home.ned_to_lla(*ned)
        s.home_ned = ned
        s.home = (lat, lon, alt) + tuple(ned) + (v.state.euler[2], True, True, True, False)
    return (s.t,) + s.home


def _truth(v: VehicleView, s: Sampler):
    st = v.state
    return ((s.t,) + st.pos_ned + st.v_ned + st.q_frd_ned + st.omega_frd + st.lam + st.f_cmd
            + st.f_actual + tuple(v.wind_ned) + (bool(st.on_ground),))


def _diagnosis(v: VehicleView, s: Sampler):
    d = v.diagnosis
    if d is None:
        return None
    return (s.t,) + tuple(d.lam_hat) + tuple(d.sigma) + tuple(bool(x) for x in d.degraded) \
        + (bool(d.held),)


# --- the table -----------------------------------------------------------------------------

VEHICLE_COMMAND = _f("vehicle_command", "double param5", "double param6", "float param1",
                     "float param2", "float param3", "float param4", "float param7",
                     "uint32_t command", "uint8_t target_system", "uint8_t target_component",
                     "uint8_t source_system", "uint16_t source_component",
                     "uint8_t confirmation", "bool from_external")

TABLE = (
    (_f("vehicle_attitude", "uint64_t timestamp_sample", "float[4] q", "float[4] delta_q_reset",
        "uint8_t quat_reset_counter"), 25, _attitude),
    (_f("vehicle_angular_velocity", "uint64_t timestamp_sample", "float[3] xyz",
        "float[3] xyz_derivative"), 25, _angular_velocity),
    (_f("vehicle_attitude_setpoint", "float yaw_sp_move_rate", "float[4] q_d",
        "float[3] thrust_body"), 25, _attitude_setpoint),
    (_f("vehicle_rates_setpoint", "float roll", "float pitch", "float yaw",
        "float[3] thrust_body", "bool reset_integral"), 50, _rates_setpoint),
    (_f("vehicle_local_position", "uint64_t timestamp_sample", "bool xy_valid", "bool z_valid",
        "bool v_xy_valid", "bool v_z_valid", "double x", "double y", "double z", "float vx",
        "float vy", "float vz", "float z_deriv", "float ax", "float ay", "float az",
        "float heading", "bool xy_global", "bool z_global", "uint64_t ref_timestamp",
        "double ref_lat", "double ref_lon", "float ref_alt", "float dist_bottom",
        "bool dist_bottom_valid", "float eph", "float epv"), 25, _local_position),
    (_f("vehicle_local_position_setpoint", "float x", "float y", "float z", "float vx",
        "float vy", "float vz", "float[3] acceleration", "float[3] thrust", "float yaw",
        "float yawspeed"), 10, _local_position_setpoint),
    (_f("trajectory_setpoint", "float[3] position", "float[3] velocity", "float[3] acceleration",
        "float[3] jerk", "float yaw", "float yawspeed"), 5, _trajectory_setpoint),
    (_f("vehicle_global_position", "uint64_t timestamp_sample", "double lat", "double lon",
        "float alt", "float alt_ellipsoid", "float delta_alt", "uint8_t lat_lon_reset_counter",
        "uint8_t alt_reset_counter", "float eph", "float epv", "float terrain_alt",
        "bool terrain_alt_valid", "bool dead_reckoning"), 10, _global_position),
    (_f("sensor_combined", "float[3] gyro_rad", "uint32_t gyro_integral_dt",
        "int32_t accelerometer_timestamp_relative", "float[3] accelerometer_m_s2",
        "uint32_t accelerometer_integral_dt", "uint8_t accelerometer_clipping",
        "uint8_t gyro_clipping", "uint8_t accel_calibration_count",
        "uint8_t gyro_calibration_count"), 25, _sensor_combined),
    (_f("vehicle_gps_position", "uint64_t timestamp_sample", "uint32_t device_id",
        "double latitude_deg", "double longitude_deg", "double altitude_msl_m",
        "double altitude_ellipsoid_m", "float s_variance_m_s", "uint8_t fix_type", "float eph",
        "float epv", "float hdop", "float vdop", "float vel_m_s", "float vel_n_m_s",
        "float vel_e_m_s", "float vel_d_m_s", "float cog_rad", "bool vel_ned_valid",
        "uint64_t time_utc_usec", "uint8_t satellites_used"), 5, _gps),
    (_f("vehicle_status", "uint64_t armed_time", "uint8_t arming_state", "uint8_t nav_state",
        "uint8_t nav_state_user_intention", "uint16_t failure_detector_status",
        "uint8_t hil_state", "uint8_t vehicle_type", "bool failsafe", "uint8_t system_type",
        "uint8_t system_id", "uint8_t component_id", "bool pre_flight_checks_pass"),
     0, _status),
    (_f("vehicle_land_detected", "bool freefall", "bool ground_contact", "bool maybe_landed",
        "bool landed", "bool in_ground_effect", "bool in_descend", "bool has_low_throttle",
        "bool at_rest"), 0, _land_detected),
    (_f("battery_status", "bool connected", "float voltage_v", "float current_a",
        "float current_average_a", "float discharged_mah", "float remaining",
        "float time_remaining_s", "float temperature", "uint8_t cell_count", "uint8_t warning",
        "uint8_t id"), 5, _battery),
    (_f("actuator_motors", "uint64_t timestamp_sample", "uint16_t reversible_flags",
        "float[12] control"), 25, _actuator_motors),
    (_f("actuator_outputs", "uint32_t noutputs", "float[16] output"), 10, _actuator_outputs),
    (_f("failure_detector_status", "bool fd_roll", "bool fd_pitch", "bool fd_alt", "bool fd_ext",
        "bool fd_arm_escs", "bool fd_battery", "bool fd_imbalanced_prop", "bool fd_motor",
        "float imbalanced_prop_metric", "uint16_t motor_failure_mask"), 10, _failure_detector),
    (_f("manual_control_setpoint", "uint64_t timestamp_sample", "bool valid",
        "uint8_t data_source", "float roll", "float pitch", "float yaw", "float throttle",
        "float flaps", "float aux1", "float aux2", "float aux3", "float aux4", "float aux5",
        "float aux6", "bool sticks_moving", "uint16_t buttons"), 0, _manual),
    (_f("home_position", "double lat", "double lon", "float alt", "float x", "float y",
        "float z", "float yaw", "bool valid_alt", "bool valid_hpos", "bool valid_lpos",
        "bool manual_home"), 0, _home),
    (_f("sitl_truth", "double[3] pos_ned", "float[3] v_ned", "float[4] q_frd_ned",
        "float[3] omega_frd", "float[4] lambda", "float[4] f_cmd", "float[4] f_actual",
        "float[3] wind_ned", "bool on_ground"), 25, _truth),
    (_f("sitl_motor_diagnosis", "float[4] lambda_hat", "float[4] sigma", "bool[4] degraded",
        "bool held"), 25, _diagnosis),
)
BY_NAME = {t.name: (t, hz, b) for t, hz, b in TABLE}
#: on-change topics also written at this rate [Hz] (PX4 republishes them)
HEARTBEAT_HZ = {"vehicle_status": 1, "vehicle_land_detected": 1}
#: topic -> minimum spacing [Hz] of its on-change samples (manual_control_setpoint)
MAX_CHANGE_HZ = {"manual_control_setpoint": 5}
ALL_TOPICS = tuple(t for t, _, _ in TABLE) + (VEHICLE_COMMAND,)
