# Two motors (1 and 2) at lambda = 0.8 in a 10 m hover.
name: two-motors-0.8-hover
description: lambda_1 = lambda_2 = 0.8 in a hover at 10 m; altitude must hold within 1.5 m
  and settle within 0.5 m in 10 s; then land.
timeout: 150
timeline:
  - arm: true
  - takeoff: 10
  - wait: {event: takeoff_complete, timeout: 30}
  - after: 3
    lambda: {1: 0.8, 2: 0.8}
  - after: 20
    land: true
  - wait: {event: landed, timeout: 60}
expect:
  alt_error_after_fault: 1.5
  recovers_within: {time: 10, threshold: 0.5}
  max_position_error: 3.0        # [m] horizontal drift from the hover point
  lands_within: 3.0
  no_crash: true
