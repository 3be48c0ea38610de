# Two motors (1 and 2) at lambda = 0.8 in a 10 m hover.
name: two-motors-0.8-hover
description: lambda_1 = lambda_2 = 0.8 in a hover at 10 m; altitude must hold within 0.5 m
  and settle within 0.1 m in 8 s; then land.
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
  alt_error_after_fault: 0.5     # [m] vs the height just before the fault
  recovers_within: {time: 8, threshold: 0.1}   # [s] until it stays within 0.1 m
  max_position_error: 1.0        # [m] horizontal drift from the hover point
  lands_within: 1.0
  no_crash: true
