"""Parameter declarations of the onboard estimator (sitl/sensors/estimator.py): the
config-only ``estimator:`` section. Defaults: PX4 SITL's IMU model (rotors_simulator
gazebo_imu_plugin, ADIS16448 figures), a u-blox M8-class GPS (5 Hz, ~0.1 s latency)."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("source", "truth", "", None, None,
          "What the controller, commander and state messages fly on: truth (the model's "
          "state) or ekf (the onboard estimator on simulated sensors).", kind="enum",
          section="estimator", choices=("truth", "ekf")),
    Param("rate_hz", 250, "Hz", 50, 1000, "Estimator (and its IMU) rate.", kind="int",
          section="estimator"),
    Param("gyro_noise_density", 3.394e-4, "rad/s/sqrt(Hz)", 0.0, 1.0,
          "Gyro white noise density (ADIS16448, PX4 SITL).", section="estimator"),
    Param("gyro_bias_walk", 3.8785e-5, "rad/s^2/sqrt(Hz)", 0.0, 1.0,
          "Gyro bias random walk (ADIS16448, PX4 SITL).", section="estimator"),
    Param("gyro_bias0", 0.001, "rad/s", 0.0, 1.0,
          "Gyro bias left after the start-up calibration, std dev per axis (PX4 SITL's "
          "turn-on bias is 0.0087; PX4 calibrates it away before arming).", section="estimator"),
    Param("accel_noise_density", 4e-3, "m/s^2/sqrt(Hz)", 0.0, 10.0,
          "Accelerometer white noise density (ADIS16448, PX4 SITL).", section="estimator"),
    Param("accel_bias_walk", 6e-3, "m/s^3/sqrt(Hz)", 0.0, 10.0,
          "Accelerometer bias random walk (ADIS16448, PX4 SITL).", section="estimator"),
    Param("accel_bias0", 0.05, "m/s^2", 0.0, 10.0,
          "Accelerometer turn-on bias std dev per axis.", section="estimator"),
    Param("gps_rate_hz", 5.0, "Hz", 1.0, 20.0, "GPS fix rate (u-blox M8 default 5 Hz).",
          section="estimator"),
    Param("gps_latency_s", 0.1, "s", 0.0, 0.5,
          "GPS measurement latency (EKF2_GPS_DELAY default 110 ms).", section="estimator"),
    Param("gps_gate_m", 5.0, "m", 0.5, 100.0,
          "GPS horizontal innovation gate: a fix further from the estimate is rejected.",
          section="estimator"),
]
