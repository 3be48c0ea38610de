"""Parameter declarations of the sensors area (see sitl/params.py): the config-only
``sensors:`` section, seeded noise and bias of the vehicle's sensor models (sitl/sensors:
what HIGHRES_IMU, GPS_RAW_INT and SCALED_PRESSURE report), and the switch that adds the
same noise to the state messages.
"""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("noise", True, "", None, None,
          "Add the noise and bias below to the sensor messages (HIGHRES_IMU, GPS_RAW_INT, "
          "SCALED_PRESSURE).", kind="bool", section="sensors"),
    Param("noise_on_state", False, "", None, None,
          "Also add the same noise to the state messages (ATTITUDE*, GLOBAL_POSITION_INT, "
          "LOCAL_POSITION_NED, VFR_HUD); off: they carry the ground truth.",
          kind="bool", section="sensors"),
    Param("seed", 0, "", 0, 2**31 - 1,
          "Noise seed (added to the vehicle seed and instance).", kind="int", section="sensors"),
    Param("gyro_noise", 0.003, "rad/s", 0.0, 10.0, "Gyro white-noise std dev per axis.",
          section="sensors"),
    Param("gyro_bias", [0.0, 0.0, 0.0], "rad/s", None, None, "Gyro bias, FRD [x, y, z].",
          kind="list", section="sensors"),
    Param("accel_noise", 0.05, "m/s^2", 0.0, 100.0, "Accelerometer white-noise std dev per axis.",
          section="sensors"),
    Param("accel_bias", [0.0, 0.0, 0.0], "m/s^2", None, None, "Accelerometer bias, FRD [x, y, z].",
          kind="list", section="sensors"),
    Param("mag_noise", 0.005, "gauss", 0.0, 10.0, "Magnetometer white-noise std dev per axis.",
          section="sensors"),
    Param("baro_noise", 0.1, "m", 0.0, 100.0, "Barometric altitude white-noise std dev.",
          section="sensors"),
    Param("baro_bias", 0.0, "m", -1000.0, 1000.0, "Barometric altitude bias.", section="sensors"),
    Param("gps_noise_h", 0.3, "m", 0.0, 100.0, "GPS horizontal position noise std dev per axis.",
          section="sensors"),
    Param("gps_noise_v", 0.5, "m", 0.0, 100.0, "GPS vertical position noise std dev.",
          section="sensors"),
    Param("gps_noise_vel", 0.05, "m/s", 0.0, 100.0, "GPS velocity noise std dev per axis.",
          section="sensors"),
    Param("gps_bias_ned", [0.0, 0.0, 0.0], "m", None, None, "GPS position bias, NED [n, e, d].",
          kind="list", section="sensors"),
    Param("attitude_noise", 0.002, "rad", 0.0, 1.0,
          "Attitude noise std dev per Euler angle (state messages, when noise_on_state).",
          section="sensors"),
]
