"""MAVLink of issue 13: WIND_COV, the vehicle's own wind estimate (as PX4 sends it from
its estimator: wind_x north, wind_y east [m/s], variances, the altitude AMSL), and what
the injected sensor and system failures change in SYS_STATUS, HIGHRES_IMU and
GPS_RAW_INT."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from sitl import failures as fl


def wind_cov(n):
    v = n.vehicle
    (wn, we, wd), var_h, var_v = v.wind_estimate()
    acc_h = math.sqrt(var_h)
    return mav.MAVLink_wind_cov_message(v.state.t_us, wn, we, wd, var_h, var_v,
                                        v.state.alt_amsl, acc_h, math.sqrt(var_v))


# --- the sensor and system failures in the status messages (sitl.failures) -----------
_HEALTH_BIT = {fl.GYRO: mav.MAV_SYS_STATUS_SENSOR_3D_GYRO,
               fl.ACCEL: mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
               fl.MAG: mav.MAV_SYS_STATUS_SENSOR_3D_MAG,
               fl.BARO: mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
               fl.GPS: mav.MAV_SYS_STATUS_SENSOR_GPS,
               fl.BATTERY: mav.MAV_SYS_STATUS_SENSOR_BATTERY,
               fl.RC_SIGNAL: mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER}
# HIGHRES_IMU fields_updated bits a failed (OFF) sensor no longer updates
_IMU_FIELDS = {fl.ACCEL: 0x007, fl.GYRO: 0x038, fl.MAG: 0x1C0, fl.BARO: 0xA00}


def unhealthy_bits(v) -> int:
    """SYS_STATUS health bits a sensor or system failure clears (present and enabled
    stay set, as PX4 reports a failed sensor it has): OFF, and STUCK (PX4's data validator
    flags a sensor whose value stops changing as stale); not WRONG, which a receiver
    cannot tell (the estimator's gating rejects it)."""
    bits = 0
    for unit, bit in _HEALTH_BIT.items():
        if v.failure_type(unit) in (fl.OFF, fl.STUCK):
            bits |= bit
    return bits


def imu_fields(v) -> int:
    """HIGHRES_IMU fields_updated: all but those of a sensor that is OFF."""
    fields = 0x1FFF
    for unit, bits in _IMU_FIELDS.items():
        if v.failure_type(unit) == fl.OFF:
            fields &= ~bits
    return fields


def gps_fix(v, g) -> tuple[int, int]:
    """(GPS_FIX_TYPE, satellites visible) of the sample ``g`` (`sitl.api.GpsSample`): no
    GPS while it is OFF."""
    if v.failure_type(fl.GPS) == fl.OFF:
        return mav.GPS_FIX_TYPE_NO_GPS, 0
    return g.fix_type, g.satellites


def estimator_status(n):
    """ESTIMATOR_STATUS as PX4 sends it: the solution flags (`VehicleView.estimator_flags`)
    and the test ratios (innovation / gate: 0 here, the figures PX4 derives are not
    modelled)."""
    v = n.vehicle
    flags = v.estimator_flags()
    h_acc = 0.3 if flags & mav.ESTIMATOR_POS_HORIZ_ABS else 99.0     # [m]
    return mav.MAVLink_estimator_status_message(v.state.t_us, flags, 0.0, 0.0, 0.0, 0.0, 0.0,
                                                0.0, h_acc, 0.5)
