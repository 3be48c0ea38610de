# Complete loss of motor 1 (MAV_CMD_INJECT_FAILURE, motor 1 OFF) in a hover at 20 m.
name: motor-loss-20m
description: Motor 1 off at 20 m. The expected outcome is a crash, written down as such.
timeout: 120
timeline:
  - arm: true
  - takeoff: 20
  - wait: {event: takeoff_complete, timeout: 40}
  - after: 3
    fail_motor: 1
  - wait: {event: [landed, {altitude_below: 0.2}], timeout: 40}
  - after: 2
# What the emulator does today (observed, not wished): with one rotor at zero thrust the
# quadrotor rolls over within about half a second (the controller has no rotor-loss mode,
# like stock PX4 on a quad); the flip detector reports "crash detected: flip" and kills
# the motors, and the vehicle falls from ~20 m, hitting the ground at well over 3 m/s a
# couple of seconds after the failure. So the expectation IS a crash, soon after the fault.
expect:
  crash: {within: 6}             # [s] after the failure: the impact, judged on ground truth
