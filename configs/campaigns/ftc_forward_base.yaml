# Base scenario of ftc_modes.yaml: hover at 10 m, then at t = 20 s a goto 250 m north at
# the cruise speed (MPC_XY_CRUISE, 5 m/s). An onset before 20 s is a fault in hover, one
# after ~26 s a fault in forward flight at 5 m/s; the run ends at t = 45 s.
name: ftc-forward-base
description: Hover at 10 m until t = 20 s, then fly north at 5 m/s; the fault comes from
  the sweep (onset 15 s in hover, 30 s in forward flight).
timeout: 90
telemetry_hz: 10
timeline:
  - arm: true
  - takeoff: 10
  - wait: {event: takeoff_complete, timeout: 25}
  - at: 20
    goto: {n: 250, e: 0, alt: 10}
  - at: 45
expect:
  no_crash: true
  alt_error_after_fault: 1.5
