"""The vehicle's sensors: ground truth (`VehicleState`) in, sensor samples (`sitl.api`
records) out, with the configured bias and noise.

Sampling is lazy: the I/O layer asks for a sample when it sends the message that carries
it (HIGHRES_IMU at 50 Hz, GPS_RAW_INT at 5 Hz ...), so the 1 kHz physics tick never pays
for noise nobody reads. Each call draws new noise from the vehicle's one random stream, in
a fixed order per sample kind, so the same calls at the same sim times give the same
values bit for bit (at any --speed).
"""
from __future__ import annotations

from sitl.api import AttitudeEstimate, BaroSample, GpsSample, ImuSample, NavEstimate, VehicleState
from sitl.model.frames import Home, euler_to_quat
from sitl.sensors import failure_types as fl
from sitl.sensors.noise import SensorNoise
from sitl.sensors.world import MAG_NED, pressure_hpa, rotate_ned_to_frd

# [m], [m], [m/s]: the accuracies a receiver claims at best, even with noise off
GPS_MIN_H_ACC, GPS_MIN_V_ACC, GPS_MIN_VEL_ACC = 0.3, 0.5, 0.1
GPS_NO_ACC = 9999.0     # [m], [m/s] what a receiver without a fix claims


class Sensors:
    """IMU, magnetometer, barometer and GPS of one vehicle (a `sitl.api.SensorView`).
    ``sec``: the ``sensors:`` config section; ``seed``: the vehicle seed (not the instance:
    one seed flies the same on any instance); ``home``: the local frame's origin;
    ``state``: the vehicle's ground truth, updated in place."""

    def __init__(self, sec: dict, seed: int, home: Home, state: VehicleState,
                 failures=None):
        self.noise = SensorNoise(sec, seed=seed)
        self.on_state = self.noise.on_state   # the state messages get the noise too
        self._home = home
        self._st = state
        # injected failures (`sitl.failures`): OFF gives zeros, STUCK the sample held at
        # the failure, GPS WRONG an offset; the noise is drawn all the same, so a failure
        # never shifts the other sensors' noise
        self._fail = failures
        self._held: dict[int, object] = {}
        self._nav = state     # what the state messages carry: the truth or the estimate

    def use_estimate(self, nav: VehicleState) -> None:
        """The state messages (`nav`, `attitude`) carry ``nav`` (the onboard estimate)."""
        self._nav = nav

    def _failed(self, unit: int, sample, off, key: int | None = None):
        """``sample`` as the failure of ``unit`` makes it (``off``: what OFF gives;
        ``key``: the STUCK hold's, when one unit has two kinds of sample)."""
        key = unit if key is None else key
        f = self._fail
        if f is None or not f.active:
            if self._held:
                self._held.clear()
            return sample
        t = f.type_of(unit)
        if t == fl.STUCK:
            return self._held.setdefault(key, sample)
        self._held.pop(key, None)
        return off if t == fl.OFF else sample

    def imu(self) -> ImuSample:
        """Accelerometer, gyro, magnetometer and barometer (draws in that order)."""
        st = self._st
        nz = self.noise
        a = nz.accel(st.accel_frd)
        g = nz.gyro(st.omega_frd)
        m = nz.mag(rotate_ned_to_frd(st.q_frd_ned, MAG_NED))
        alt = nz.baro_alt(st.alt_amsl)
        if self._fail is not None and self._fail.active:
            z = (0.0, 0.0, 0.0)
            a, g, m = self._failed(fl.ACCEL, a, z), self._failed(fl.GYRO, g, z), \
                self._failed(fl.MAG, m, z)
            alt = self._failed(fl.BARO, alt, 0.0)
            return (st.t_us, a, g, m, alt, pressure_hpa(alt) if alt else 0.0)
        return (st.t_us, a, g, m, alt, pressure_hpa(alt))

    def baro(self) -> BaroSample:
        st = self._st
        alt = self.noise.baro_alt(st.alt_amsl)
        if self._fail is not None and self._fail.active:
            alt = self._failed(fl.BARO, alt, 0.0, key=-1)   # its own STUCK hold
            return BaroSample(st.t_us, alt, pressure_hpa(alt) if alt else 0.0)
        return BaroSample(st.t_us, alt, pressure_hpa(alt))

    def _noisy_position(self, st: VehicleState) -> NavEstimate:
        """(lat, lon, alt, pos_ned, v_ned) with the GPS error (position, then velocity)."""
        nz = self.noise
        off = nz.gps_offset_ned()
        pos = (st.pos_ned[0] + off[0], st.pos_ned[1] + off[1], st.pos_ned[2] + off[2])
        lat, lon, alt = self._home.ned_to_lla(*pos)
        return lat, lon, alt, pos, nz.gps_vel(st.v_ned)

    def gps(self) -> GpsSample:
        st = self._st
        lat, lon, alt, pos, vel = self._noisy_position(st)
        nz = self.noise
        f = self._fail
        if f is not None and f.active:
            t = f.type_of(fl.GPS)
            if t == fl.WRONG:     # the receiver reports a position off by value [m] north
                lat, lon, alt = self._home.ned_to_lla(pos[0] + f.value_of(fl.GPS), pos[1],
                                                      pos[2])
            s = GpsSample(st.t_us, lat, lon, alt, vel, max(nz.gps_h_sd, GPS_MIN_H_ACC),
                          max(nz.gps_v_sd, GPS_MIN_V_ACC), max(nz.gps_vel_sd, GPS_MIN_VEL_ACC))
            return self._failed(fl.GPS, s, GpsSample(st.t_us, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0),
                                                     GPS_NO_ACC, GPS_NO_ACC, GPS_NO_ACC))
        return GpsSample(st.t_us, lat, lon, alt, vel, max(nz.gps_h_sd, GPS_MIN_H_ACC),
                         max(nz.gps_v_sd, GPS_MIN_V_ACC), max(nz.gps_vel_sd, GPS_MIN_VEL_ACC))

    def nav(self) -> NavEstimate:
        """Position/velocity for the state messages: truth (or the onboard estimate)
        unless ``noise_on_state``."""
        st = self._nav
        if not self.on_state:
            return (st.lat_deg, st.lon_deg, st.alt_amsl, st.pos_ned, st.v_ned)
        return self._noisy_position(st)

    def attitude(self) -> AttitudeEstimate:
        """Attitude/rates for the state messages: truth (or the onboard estimate) unless
        ``noise_on_state``."""
        st = self._nav
        if not self.on_state:
            return (st.euler, st.q_frd_ned, st.omega_frd)
        e = self.noise.euler(st.euler)
        return (e, euler_to_quat(*e), self.noise.gyro(st.omega_frd))
