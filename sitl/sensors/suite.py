"""The vehicle's sensors as one reader sees them: ground truth (`VehicleState`) plus the
vehicle's sensor errors (`sitl.sensors.models.SensorModels`: bias random walk, baro drift,
the GPS fix of each epoch, the Earth's field at home) plus this reader's white noise, out
as `sitl.api` records.

Sampling is lazy: the I/O layer asks for a sample when it sends the message that carries
it (HIGHRES_IMU at 50 Hz, GPS_RAW_INT at 5 Hz ...), so the physics tick never pays for
noise nobody reads. The white noise comes from this reader's one random stream, in a
fixed order per sample kind; the slow errors are the vehicle's and depend on sim time
only, so the same calls at the same sim times give the same values bit for bit (at any
--speed), and a reader never changes what another measures.
"""
from __future__ import annotations

from sitl.api import AttitudeEstimate, BaroSample, GpsSample, ImuSample, NavEstimate, VehicleState
from sitl.model.frames import Home, euler_to_quat
from sitl.sensors import failure_types as fl
from sitl.sensors.models import SensorModels
from sitl.sensors.noise import SensorNoise
from sitl.sensors.world import pressure_hpa, rotate_ned_to_frd

# [m], [m], [m/s]: the accuracies a receiver claims at best, even with noise off
GPS_MIN_H_ACC, GPS_MIN_V_ACC, GPS_MIN_VEL_ACC = 0.3, 0.5, 0.1
GPS_NO_ACC = 9999.0     # [m], [m/s] what a receiver without a fix claims
FIX_NONE, FIX_3D = 1, 3   # MAVLink GPS_FIX_TYPE: NO_FIX, 3D_FIX


class Sensors:
    """IMU, magnetometer, barometer and GPS of one vehicle (a `sitl.api.SensorView`).
    ``sec``: the ``sensors:`` config section; ``seed``: the seed of this reader's white
    noise (the vehicle seed: one seed flies the same on any instance); ``home``: the local
    frame's origin; ``state``: the vehicle's ground truth, updated in place;
    ``failures``: the vehicle's `sitl.failures.Failures`; ``models``: the vehicle's
    `SensorModels` (a new one, from ``seed``, when None)."""

    def __init__(self, sec: dict, seed: int, home: Home, state: VehicleState,
                 failures=None, models: SensorModels | None = None):
        self.noise = SensorNoise(sec, seed=seed)
        self.models = models if models is not None else SensorModels(sec, seed, home)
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
        nz, md = self.noise, self.models
        t = st.t_us * 1e-6
        a = nz.n3(st.accel_frd, md.accel_sd, md.accel_bias.at(t))
        g = nz.n3(st.omega_frd, md.gyro_sd, md.gyro_bias.at(t))
        m = nz.n3(rotate_ned_to_frd(st.q_frd_ned, md.mag_ned), md.mag_sd)
        alt = nz.n1(st.alt_amsl + md.baro_error(t), md.baro_sd)
        if self._fail is not None and self._fail.active:
            z = (0.0, 0.0, 0.0)
            a, g, m = self._failed(fl.ACCEL, a, z), self._failed(fl.GYRO, g, z), \
                self._failed(fl.MAG, m, z)
            alt = self._failed(fl.BARO, alt, 0.0)
            return (st.t_us, a, g, m, alt, pressure_hpa(alt) if alt else 0.0)
        return (st.t_us, a, g, m, alt, pressure_hpa(alt))

    def baro(self) -> BaroSample:
        """Barometric altitude AMSL [m] (true + bias + drift + noise) and the ISA static
        pressure [hPa] at it."""
        st = self._st
        md = self.models
        alt = self.noise.n1(st.alt_amsl + md.baro_error(st.t_us * 1e-6), md.baro_sd)
        if self._fail is not None and self._fail.active:
            alt = self._failed(fl.BARO, alt, 0.0, key=-1)   # its own STUCK hold
            return BaroSample(st.t_us, alt, pressure_hpa(alt) if alt else 0.0)
        return BaroSample(st.t_us, alt, pressure_hpa(alt))

    def _noisy_position(self, st: VehicleState) -> NavEstimate:
        """(lat, lon, alt, pos_ned, v_ned) with the state messages' noise (position, then
        velocity): ``sensors.noise_on_state``."""
        nz = self.noise
        off = nz.gps_offset_ned()
        pos = (st.pos_ned[0] + off[0], st.pos_ned[1] + off[1], st.pos_ned[2] + off[2])
        lat, lon, alt = self._home.ned_to_lla(*pos)
        return lat, lon, alt, pos, nz.gps_vel(st.v_ned)

    def gps(self) -> GpsSample:
        """The newest fix the receiver has delivered: measured ``gps_latency_s`` ago on the
        ``gps_rate_hz`` grid (the truth then, from the truth now and its velocity), with
        the vehicle's GPS error of that epoch; fix type, satellites and dilution too."""
        st = self._st
        gm = self.models.gps
        k = max(0, gm.newest(st.t_us * 1e-6))
        dn, de, dd, dvn, dve, dvd, sats, hdop, vdop, h, v, w = gm.fix(k)
        age = st.t_us * 1e-6 - k / gm.rate_hz      # [s] since it was measured
        p, vel = st.pos_ned, st.v_ned
        b = self.noise.gps_bias
        pos = (p[0] - vel[0] * age + dn + b[0], p[1] - vel[1] * age + de + b[1],
               p[2] - vel[2] * age + dd + b[2])
        vel = (vel[0] + dvn, vel[1] + dve, vel[2] + dvd)
        t_us = int(round(k * 1e6 / gm.rate_hz))
        acc = (max(h, GPS_MIN_H_ACC), max(v, GPS_MIN_V_ACC), max(w, GPS_MIN_VEL_ACC))
        f = self._fail
        if f is not None and f.active:
            if f.type_of(fl.GPS) == fl.WRONG:   # a position off by value [m] north
                pos = (pos[0] + f.value_of(fl.GPS), pos[1], pos[2])
            lat, lon, alt = self._home.ned_to_lla(*pos)
            s = GpsSample(t_us, lat, lon, alt, vel, *acc, FIX_3D, sats, hdop, vdop)
            return self._failed(fl.GPS, s, GpsSample(
                st.t_us, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0), GPS_NO_ACC, GPS_NO_ACC, GPS_NO_ACC,
                FIX_NONE, 0, 99.99, 99.99))
        lat, lon, alt = self._home.ned_to_lla(*pos)
        return GpsSample(t_us, lat, lon, alt, vel, *acc, FIX_3D, sats, hdop, vdop)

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
        return (e, euler_to_quat(*e), self.noise.n3(st.omega_frd, self.models.gyro_sd))
