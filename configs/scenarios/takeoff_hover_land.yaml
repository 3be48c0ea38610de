# The smallest useful flight: up, hold, down, disarmed on the ground.
name: takeoff-hover-land
description: Take off to 5 m, hover 10 s, land where it took off.
timeout: 120
timeline:
  - arm: true
  - takeoff: 5
  - wait: {event: takeoff_complete, timeout: 30}
  - after: 10           # [s sim] hover
    label: hovered
    param: {MPC_LAND_SPEED: 0.8}   # [m/s] PARAM_SET, echoed back before the next step
  - land: true
  - wait: {event: landed, timeout: 60}
  - wait: {event: disarmed, timeout: 10}
expect:
  lands_within: 1.0
  max_touchdown_speed: 0.9       # [m/s] MPC_LAND_SPEED 0.8 was set on the way down
  max_tilt: 15
  heading: {target: 0, tol: 10, at: hovered}
  no_crash: true
  ends_disarmed: true
