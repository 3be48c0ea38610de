# Hover at 20 m, then the GPS fails (PX4's MAV_CMD_INJECT_FAILURE, GPS OFF): dead
# reckoning for EKF2_NOAID_TOUT (5 s), then the position is invalid and the vehicle
# descends and lands without a crash. The air is the vehicle's (campaign gps_loss_in_wind).
name: gps-loss-hover-20m
description: 20 m hover, GPS off at t = 25 s; PX4's reaction is to descend and land.
timeout: 120
telemetry_hz: 10
timeline:
  - arm: true
  - takeoff: 20
  - wait: {event: takeoff_complete, timeout: 30}
  - at: 25
    failure: {unit: gps, type: "off"}
  - wait: {event: {mode: LAND}, timeout: 15}
  - wait: {event: landed, timeout: 60}
expect:
  no_crash: true
  max_touchdown_speed: 1.5
