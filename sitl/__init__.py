"""sitl: a MAVLink software-in-the-loop quadrotor emulator (PX4-flavoured) with per-motor
effectiveness faults Lambda = diag(lambda_1..4)."""
__version__ = "0.1.0"
