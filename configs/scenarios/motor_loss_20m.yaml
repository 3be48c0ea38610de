# Complete loss of motor 1 (MAV_CMD_INJECT_FAILURE motor 1 OFF) in a hover at 20 m.
name: motor-loss-20m
description: Motor 1 off at 20 m. EXPECTED OUTCOME written down honestly - see the comment
  on `expect` below; this scenario checks that the emulator shows it.
timeout: 120
timeline:
  - arm: true
  - takeoff: 20
  - wait: {event: takeoff_complete, timeout: 40}
  - after: 3
    fail_motor: 1
  - wait: {event: [landed, crash], timeout: 40}
  - after: 2
# A quadrotor with one rotor gone cannot hold yaw and roll/pitch at once; the controller
# here (like stock PX4 for a quad) has no rotor-loss mode, so the vehicle falls.
expect:
  crash: {within: 15}            # [s] after the failure
