# Motor 2 off for 0.15 s (INJECT_FAILURE OFF with a duration) in a 20 m hover: a short
# outage the controller can ride out, unlike the permanent loss of motor_loss_20m.yaml.
name: motor-glitch-recovery
description: Motor 2 cut for 0.15 s at 20 m, then restored; the vehicle must stay level
  enough (tilt < 40 deg), keep its height within 0.5 m and land normally.
timeout: 100
timeline:
  - arm: true
  - takeoff: 20
  - wait: {event: takeoff_complete, timeout: 40}
  - after: 3
    # The vehicle ends the outage itself after 0.15 s of sim time (INJECT_FAILURE param5),
    # so it lasts exactly that long at any --speed, whatever the client's latency.
    fail_motor: {motors: 2, duration: 0.15}
  - after: 10
    land: true
  - wait: {event: landed, timeout: 60}
expect:
  no_crash: true
  max_tilt: 40             # [deg] measured ~28 deg at the worst of the outage
  alt_error_after_fault: 0.5
  max_position_error: 1.0
  lands_within: 1.0
