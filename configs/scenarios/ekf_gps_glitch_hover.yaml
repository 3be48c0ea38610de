# The onboard estimator (estimator.source: ekf) in a 10 m hover: the GPS jumps 20 m north
# for 6 s (MAV_CMD_INJECT_FAILURE GPS WRONG, param4 20 m, param5 6 s); the innovation gate
# rejects it, the vehicle dead-reckons on the GPS velocity and barely moves (the truth
# CSV judges it); then the barometer fails and the altitude holds on the GPS height.
name: ekf-gps-glitch-hover
description: EKF hover, GPS WRONG 20 m for 6 s then baro off; position within 2 m, altitude within 1 m.
vehicle:
  estimator: {source: ekf}
timeout: 90
telemetry_hz: 10
timeline:
  - arm: true
  - takeoff: 10
  - wait: {event: takeoff_complete, timeout: 25}
  - at: 20
    failure: {unit: gps, type: wrong, value: 20, duration: 6}
  - at: 32
    failure: {unit: baro, type: "off"}
  - at: 55
expect:
  no_crash: true
  max_position_error: 2.0
  alt_error_after_fault: 1.0
