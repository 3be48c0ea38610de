# Motor 1 loses 30 % of its effectiveness (lambda_1 = 0.7) while flying a square.
name: lambda1-0.7-mission
description: lambda_1 = 0.7 set over MAVLink 5 s into a square mission; the mission must
  still complete, level, and the vehicle must land at home.
timeout: 220
timeline:
  - arm: true
  - takeoff: 10
  - wait: {event: takeoff_complete, timeout: 30}
  - mission:
      waypoints: [[20, 0, 10], [20, 20, 10], [0, 20, 10], [0, 0, 10]]
  - start_mission: true
  - after: 5
    lambda: {1: 0.7}              # SIM_MOT1_LAMBDA over PARAM_SET
  - wait: {event: mission_complete, timeout: 150}
  - land: true
  - wait: {event: landed, timeout: 60}
expect:
  mission_complete_within: 40
  waypoints_reached: 1.0
  alt_error_after_fault: {max: 0.5, settle: 0}   # [m] vs the height just before the fault
  lands_within: 1.5
  no_crash: true
