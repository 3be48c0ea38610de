# Hover at 20 m in an 8 m/s west wind with light turbulence, then the GPS fails (PX4's
# MAV_CMD_INJECT_FAILURE, GPS OFF): dead reckoning for EKF2_NOAID_TOUT (5 s), then the
# position is invalid and the vehicle descends and lands, without a crash.
name: wind-gps-loss-hover
description: 20 m hover in wind, GPS off at t = 25 s; PX4's reaction is to descend and land.
timeout: 120
telemetry_hz: 10
timeline:
  - wind: {speed: 8, direction: 270, turbulence: 7.7}
  - arm: true
  - takeoff: 20
  - wait: {event: takeoff_complete, timeout: 30}
  - at: 25
    failure: {unit: gps, type: "off"}
  - wait: {event: {mode: LAND}, timeout: 15}
  - wait: {event: landed, timeout: 60}
expect:
  no_crash: true
