"""Parameter declarations of the motor-diagnosis area (issue 14, sitl/control/diagnosis.py):
the online estimator of each motor's effectiveness lambda_i, its isolation thresholds and
the switch of CTL_FTC_MODE 3 to the rotor-loss controller. PX4 has no such estimator; the
names follow PX4's style (FD_* is PX4's failure-detector group).
"""
from sitl.params import Param

PARAMS: list[Param] = [
    Param("FD_EST_EN", 1, "", 0, 1,
          "Motor effectiveness estimator: 0 off (no lam_hat, no isolation, mode 3 acts as 0), "
          "1 on.", kind="int", choices=(0, 1)),
    Param("FD_EST_Q", 0.01, "1/s", 1e-5, 1.0,
          "Random-walk intensity of lambda in the estimator (variance per second): larger "
          "tracks slow changes faster, with a noisier lam_hat."),
    Param("FD_EST_GATE", 30.0, "1", 5.0, 1000.0,
          "Normalised-innovation gate of one 20 ms window: above it the estimator treats "
          "the window as a fault onset and re-opens its covariance."),
    Param("FD_LAM_THR", 0.9, "1", 0.05, 0.99,
          "A motor is degraded when lam_hat + FD_LAM_CONF sigma is below this."),
    Param("FD_LAM_HYST", 0.03, "1", 0.0, 0.5,
          "Healthy again when lam_hat - FD_LAM_CONF sigma is above FD_LAM_THR + this."),
    Param("FD_LAM_CONF", 3.0, "1", 0.0, 10.0,
          "Confidence of the isolation decisions, in estimator sigmas."),
    Param("FD_FTC_MARG", 0.05, "1", 0.0, 0.5,
          "CTL_FTC_MODE 3 flies the rotor-loss controller when a motor's lam_hat is "
          "confidently below the hover-with-yaw bound m g / (4 f_max) minus this margin."),
]
