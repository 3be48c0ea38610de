"""Parameter declarations of the sensors area (see sitl/params.py): the config-only
``sensors:`` section, the vehicle's sensor models (sitl/sensors/models.py: IMU noise
density and bias walk, Earth field, baro noise and drift, GPS rate, latency and noise;
what HIGHRES_IMU, GPS_RAW_INT, SCALED_PRESSURE report and the onboard estimator fuses),
and the switch that adds noise to the state messages.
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
    # IMU: TDK ICM-42688-P (Pixhawk 6C / 6X) datasheet noise densities; the bias random
    # walk of Kalibr's imu.yaml example (ADIS16448 from its datasheet; a datasheet gives
    # the bias instability, not the walk)
    Param("imu_rate_hz", 250.0, "Hz", 50.0, 8000.0,
          "IMU output rate: one sample's white noise is density * sqrt(rate).",
          section="sensors"),
    Param("gyro_noise_density", 4.887e-5, "rad/s/sqrt(Hz)", 0.0, 1.0,
          "Gyro white noise density (ICM-42688-P: 2.8 mdps/sqrt(Hz)).", section="sensors"),
    Param("gyro_bias_walk", 2.66e-5, "rad/s^2/sqrt(Hz)", 0.0, 1.0,
          "Gyro bias random walk (Kalibr imu.yaml example, ADIS16448).", section="sensors"),
    Param("gyro_bias0", 0.001, "rad/s", 0.0, 1.0,
          "Gyro bias left after the start-up calibration, std dev per axis (PX4 SITL's "
          "turn-on bias is 0.0087; PX4 calibrates it away before arming).", section="sensors"),
    Param("gyro_bias", [0.0, 0.0, 0.0], "rad/s", None, None,
          "Gyro constant bias, FRD [x, y, z] (added to the random turn-on bias).",
          kind="list", section="sensors"),
    Param("accel_noise_density", 6.865e-4, "m/s^2/sqrt(Hz)", 0.0, 10.0,
          "Accelerometer white noise density (ICM-42688-P: 70 ug/sqrt(Hz)).",
          section="sensors"),
    Param("accel_bias_walk", 4.33e-4, "m/s^3/sqrt(Hz)", 0.0, 10.0,
          "Accelerometer bias random walk (Kalibr imu.yaml example, ADIS16448; PX4 SITL's "
          "gazebo_imu_plugin uses 6e-3, twice the datasheet's 3e-3).", section="sensors"),
    Param("accel_bias0", 0.02, "m/s^2", 0.0, 10.0,
          "Accelerometer bias left after the calibration, std dev per axis (~2 mg; the "
          "zero-g offset before calibration is ~+-20 mg, ICM-42688-P and BMI088). In hover "
          "it is a tilt error of bias/g no estimator can tell apart, and a heading error "
          "tan(inclination) times that through the magnetometer.", section="sensors"),
    Param("accel_bias", [0.0, 0.0, 0.0], "m/s^2", None, None,
          "Accelerometer constant bias, FRD [x, y, z] (added to the turn-on bias).",
          kind="list", section="sensors"),
    Param("mag_noise", 0.005, "gauss", 0.0, 10.0, "Magnetometer white-noise std dev per axis.",
          section="sensors"),
    Param("mag_year", 2026.0, "year", 2025.0, 2030.0,
          "Decimal year of the Earth's field at home (World Magnetic Model WMM2025, "
          "pygeomag): declination, inclination and intensity.", section="sensors"),
    # barometer: MS5611 (Pixhawk) at OSR 4096: 0.012 mbar RMS, ~0.1 m
    Param("baro_noise", 0.1, "m", 0.0, 100.0,
          "Barometric altitude white-noise std dev (MS5611, OSR 4096).", section="sensors"),
    Param("baro_bias", 0.0, "m", -1000.0, 1000.0, "Barometric altitude constant bias.",
          section="sensors"),
    Param("baro_drift", 0.3, "m", 0.0, 100.0,
          "Barometric altitude drift (Gauss-Markov) std dev: the slow thermal and "
          "weather drift of the static pressure.", section="sensors"),
    Param("baro_drift_tau", 600.0, "s", 1.0, 1e6, "Correlation time of the baro drift.",
          section="sensors"),
    # GPS: u-blox M8/M9 (5-10 Hz navigation rate; EKF2_GPS_DELAY 110 ms)
    Param("gps_rate_hz", 5.0, "Hz", 1.0, 20.0, "GPS fix rate (u-blox M8 default 5 Hz).",
          section="sensors"),
    Param("gps_latency_s", 0.1, "s", 0.0, 0.5,
          "GPS measurement latency (EKF2_GPS_DELAY default 110 ms).", section="sensors"),
    Param("gps_noise_h", 0.3, "m", 0.0, 100.0,
          "GPS horizontal position noise std dev per axis with 13 satellites (scaled by "
          "sqrt(13 / satellites); satellites vary 10-16).", section="sensors"),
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
