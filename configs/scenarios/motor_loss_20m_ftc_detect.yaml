# Complete loss of motor 1 (MAV_CMD_INJECT_FAILURE, motor 1 OFF) in a hover at 20 m, with
# the rotor-loss mode and its detector (CTL_FTC_MODE = 2, sitl/control/ftc_detect.py).
name: motor-loss-20m-ftc-detect
description: Motor 1 off at 20 m with CTL_FTC_MODE 2; the loss is detected from the rate
  response, the vehicle spins on the other three rotors, recovers and lands.
vehicle: {params: {CTL_FTC_MODE: 2}}
timeout: 150
timeline:
  - arm: true
  - takeoff: 20
  - wait: {event: takeoff_complete, timeout: 40}
  - after: 3
    fail_motor: 1
  - after: 10
    land: true
  - wait: {event: landed, timeout: 60}
  - after: 2
# What the emulator does (observed in-process, tests/test_ftc_detect.py): the detector names
# motor 1 after 6 ms (on noise-free ground-truth rates; a real IMU would be slower). By then
# the nose-down pitch rate is ~0.8 rad/s, which three rotors cannot stop until the spin
# builds up, so the transient is harder than with perfect detection
# (motor_loss_20m_ftc.yaml): tilt peaks at ~35 deg, the vehicle sinks ~4 m and drifts
# ~1 m, then spins at ~9.7 rad/s on the hover point and lands at ~0.7 m/s.
expect:
  alt_error_after_fault: 6.0     # [m] vs the height just before the fault (~4.1 measured)
  max_tilt: 45                   # [deg] (~35 measured)
  lands_within: 2.0              # [m] from home
  max_touchdown_speed: 1.2       # [m/s] (~0.7 measured; SIM_CRASH_SPD is 3)
  no_crash: true
