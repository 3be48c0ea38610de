"""Parameter declarations of the onboard estimator (sitl/sensors/estimator.py): the
config-only ``estimator:`` section. The sensors it fuses are the vehicle's
(``sensors:``, sitl/paramdefs/sensors.py)."""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("source", "truth", "", None, None,
          "What the controller, commander and state messages fly on: truth (the model's "
          "state) or ekf (the onboard estimator on simulated sensors).", kind="enum",
          section="estimator", choices=("truth", "ekf")),
    Param("rate_hz", 100, "Hz", 50, 1000,
          "Estimator update rate (EKF2_PREDICT_US 10 ms: 100 Hz); it takes the IMU "
          "down-sampled to it (white noise of the density at this rate: the average of "
          "the sensor's samples over the interval, as PX4's IMU down-sampler).", kind="int",
          section="estimator"),
    Param("gps_gate_m", 5.0, "m", 0.5, 100.0,
          "GPS horizontal innovation gate: a fix further from the estimate is rejected.",
          section="estimator"),
]
