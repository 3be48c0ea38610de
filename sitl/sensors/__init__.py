"""Sensors: what the vehicle's IMU, magnetometer, barometer and GPS report, from the ground
truth and the ``sensors:`` config. Owned by the vehicle; the I/O layers only encode the
samples (`sitl.api.SensorView`). Above the model, below control in the layer order;
imports no asyncio, pymavlink or zenoh.

    models.py     SensorModels: the vehicle's sensor errors that vary slowly (IMU bias
                  random walk, baro drift, GPS fixes, satellites, dilution) and the
                  Earth's field at home (WMM), shared by every reader
    noise.py      SensorNoise: one reader's seeded white noise
    world.py      ISA pressure, NED -> FRD
    suite.py      Sensors: state in, samples out (MAVLink, ULog, the diagnosis)
    estimator.py  the onboard estimator (estimator.source: ekf)
"""
from sitl.sensors.models import SensorModels
from sitl.sensors.noise import SensorNoise
from sitl.sensors.suite import Sensors
from sitl.sensors.world import pressure_hpa, rotate_ned_to_frd

__all__ = ["SensorModels", "SensorNoise", "Sensors", "pressure_hpa", "rotate_ned_to_frd"]
