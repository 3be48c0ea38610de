"""Read-outs of the vehicle's parts: small immutable records and the sensor and geodesy
views the I/O layers read through `sitl.api.VehicleView` (re-exported there; import them
from `sitl.api`). SI units, NED/FRD frames, sim time in us."""
from __future__ import annotations

from typing import NamedTuple, Protocol

# --- read-outs of the vehicle's parts (small immutable records) ------------------------

Vec3 = tuple[float, float, float]


class BatteryReading(NamedTuple):
    """The battery model's read-out, SI units (BATTERY_STATUS, SYS_STATUS, Zenoh status)."""

    voltage: float          # [V] terminal voltage of the pack
    current: float          # [A]
    remaining: float        # [1] state of charge 0..1
    consumed_mah: float     # [mAh]
    energy_j: float         # [J] consumed
    time_remaining: float   # [s] at the recent average current; 0 = not known yet
    charge_state: int       # MAV_BATTERY_CHARGE_STATE for the BAT_*_THR levels (1 ok .. 4)


# The samples the 50 Hz streams take (the IMU, and the estimates in the state messages)
# are plain tuples, unpacked by position: a NamedTuple costs 2.5x a tuple to build (tried).
ImuSample = tuple[int, Vec3, Vec3, Vec3, float, float]
"""What the IMU, magnetometer and barometer report at one instant (HIGHRES_IMU):
(t_us, accel_frd specific force [m/s^2] (-g on z at rest), gyro_frd [rad/s], mag_frd
[gauss], baro_alt_amsl [m], pressure_hpa [hPa] at that altitude (ISA))."""

NavEstimate = tuple[float, float, float, Vec3, Vec3]
"""Position and velocity as the vehicle reports them (the state messages): (lat_deg,
lon_deg, alt_amsl [m], pos_ned [m] local, v_ned [m/s]); ground truth, or with the GPS
noise when ``sensors.noise_on_state`` is set."""

AttitudeEstimate = tuple[Vec3, tuple[float, float, float, float], Vec3]
"""Attitude as the vehicle reports it: (euler roll, pitch, yaw [rad], q_frd_ned (w, x, y,
z), omega_frd [rad/s]); truth, or noisy with ``noise_on_state``."""



class MotorDiagnosis(NamedTuple):
    """What the vehicle believes about its motors (issue 14's online estimator): per motor
    1..4 in the model's numbering, lam_hat the estimated effectiveness [1] (1 = healthy),
    sigma its 1-sigma uncertainty [1], degraded the isolation flag; held is True while the
    estimator holds its last estimate (a bad sample, the vehicle on the ground)."""
    lam_hat: tuple[float, float, float, float]
    sigma: tuple[float, float, float, float]
    degraded: tuple[bool, bool, bool, bool]
    held: bool


class BaroSample(NamedTuple):
    """A barometer reading alone (SCALED_PRESSURE)."""

    t_us: int
    alt_amsl: float         # [m]
    pressure_hpa: float     # [hPa]


class GpsSample(NamedTuple):
    """A GPS fix (GPS_RAW_INT): noisy position and velocity, the receiver's claimed
    accuracies, fix type, satellites and dilution; t_us: when it was measured."""

    t_us: int
    lat_deg: float
    lon_deg: float
    alt_amsl: float         # [m]
    v_ned: Vec3             # [m/s]
    h_acc: float            # [m] horizontal accuracy (1 sigma)
    v_acc: float            # [m] vertical accuracy
    vel_acc: float          # [m/s] speed accuracy
    fix_type: int = 3       # MAVLink GPS_FIX_TYPE (3: 3D fix)
    satellites: int = 12    # used in the fix
    hdop: float = 0.8       # [1] horizontal dilution of precision
    vdop: float = 1.2       # [1] vertical dilution of precision


class GeoFrame(Protocol):
    """The geodetic origin of a vehicle's local NED frame (`sitl.model.frames.Home`)."""

    @property
    def alt_amsl(self) -> float: ...            # [m] altitude of the origin
    def ned_to_lla(self, n: float, e: float, d: float) -> tuple[float, float, float]: ...
    def lla_to_ned(self, lat_deg: float, lon_deg: float,
                   alt_amsl: float) -> tuple[float, float, float]: ...


class SensorView(Protocol):
    """The vehicle's sensors (`sitl.sensors.Sensors`), bound to its ground truth. Each call
    takes a sample now and draws new noise: call once per message sent."""

    def imu(self) -> ImuSample: ...
    def baro(self) -> BaroSample: ...
    def gps(self) -> GpsSample: ...
    def nav(self) -> NavEstimate: ...             # for the state messages
    def attitude(self) -> AttitudeEstimate: ...   # for the state messages
