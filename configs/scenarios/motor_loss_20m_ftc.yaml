# Complete loss of motor 1 (MAV_CMD_INJECT_FAILURE, motor 1 OFF) in a hover at 20 m, with
# the rotor-loss fault-tolerant mode on (CTL_FTC_MODE = 1, sitl/control/ftc.py).
name: motor-loss-20m-ftc
description: Motor 1 off at 20 m with CTL_FTC_MODE 1; the vehicle gives up yaw, spins at
  ~9.7 rad/s on the other three rotors, holds the hover point and lands.
vehicle: {params: {CTL_FTC_MODE: 1}}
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
# What the emulator does (observed in-process, tests/test_ftc_rotor_loss.py): the fault is
# known at once (the controller reads the applied Lambda: a perfect detector, which no real
# vehicle has). The spin builds up over ~2 s (Izz / k_r = 1.16 s) to ~9.7 rad/s; meanwhile
# the vehicle sinks ~0.8 m (the two rotors beside the lost one sit at f_max) and drifts
# ~0.7 m; tilt peaks at ~22-26 deg (the relaxed hover itself cones at ~17-18 deg). It is
# back within ~0.2 m of the hover point after ~6 s and lands at ~0.7 m/s (MPC_LAND_SPEED).
expect:
  alt_error_after_fault: 1.5     # [m] vs the height just before the fault (~0.8 measured)
  max_tilt: 40                   # [deg] (~26 measured)
  lands_within: 1.5              # [m] from home (~0.2 measured)
  max_touchdown_speed: 1.2       # [m/s] (~0.7 measured; SIM_CRASH_SPD is 3)
  no_crash: true
