"""Sensors: what the vehicle's IMU, magnetometer, barometer and GPS report, from the ground
truth and the ``sensors:`` config (seeded bias and noise). Owned by the vehicle; the I/O
layers only encode the samples (`sitl.api.SensorView`). Above the model, below control
in the layer order; imports no asyncio, pymavlink or zenoh.

    noise.py  SensorNoise: the seeded random stream and the per-quantity noise
    world.py  magnetic field, ISA pressure, NED -> FRD
    suite.py  Sensors: state in, samples out
"""
from sitl.sensors.noise import SensorNoise
from sitl.sensors.suite import Sensors
from sitl.sensors.world import MAG_NED, pressure_hpa, rotate_ned_to_frd

__all__ = ["MAG_NED", "SensorNoise", "Sensors", "pressure_hpa", "rotate_ned_to_frd"]
