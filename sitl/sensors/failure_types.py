"""The failures MAV_CMD_INJECT_FAILURE can inject (MAVLink FAILURE_UNIT / FAILURE_TYPE,
common.xml), the types PX4 implements for each unit and the instances: one table, read by
the sensors (what a failed sensor gives), the vehicle's `sitl.failures`, the MAVLink
handler and the scenarios."""
from __future__ import annotations

# MAVLink FAILURE_UNIT / FAILURE_TYPE values (common.xml)
GYRO, ACCEL, MAG, BARO, GPS = 0, 1, 2, 3, 4
BATTERY, MOTOR, RC_SIGNAL, MAVLINK_SIGNAL = 100, 101, 104, 105
OK, OFF, STUCK, GARBAGE, WRONG, SLOW, DELAYED, INTERMITTENT = range(8)
UNIT_NAMES = {GYRO: "gyro", ACCEL: "accel", MAG: "mag", BARO: "baro", GPS: "gps",
              BATTERY: "battery", MOTOR: "motor", RC_SIGNAL: "rc_signal",
              MAVLINK_SIGNAL: "mavlink_signal"}
TYPE_NAMES = {OK: "ok", OFF: "off", STUCK: "stuck", GARBAGE: "garbage", WRONG: "wrong",
              SLOW: "slow", DELAYED: "delayed", INTERMITTENT: "intermittent"}
# unit -> the failure types (besides OK) it takes, as PX4 implements them (docs/failures.md:
# PX4's failure_injection module and the simulators; RC_SIGNAL and MAVLINK_SIGNAL OFF are
# the issue's, PX4 answers UNSUPPORTED for them)
TYPES = {GYRO: (OFF, STUCK), ACCEL: (OFF, STUCK), MAG: (OFF, STUCK), BARO: (OFF, STUCK),
         GPS: (OFF, STUCK, WRONG), BATTERY: (OFF, WRONG), MOTOR: (OFF, WRONG),
         RC_SIGNAL: (OFF,), MAVLINK_SIGNAL: (OFF,)}
# unit -> how many instances it has (instance 0: all of them)
INSTANCES = {GYRO: 1, ACCEL: 1, MAG: 1, BARO: 1, GPS: 1, BATTERY: 1, MOTOR: 4,
             RC_SIGNAL: 1, MAVLINK_SIGNAL: 1}
GPS_WRONG_M = 20.0     # [m] the default GPS WRONG offset, north (param4 sets it)


def supported(unit: int, ftype: int) -> bool:
    """True when ``unit`` takes ``ftype`` (OK clears any supported unit)."""
    return unit in TYPES and (ftype == OK or ftype in TYPES[unit])
