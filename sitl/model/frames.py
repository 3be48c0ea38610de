"""The ONLY conversion between the model frames (inertial N-W-Up, body F-L-U) and the
MAVLink frames (local NED, body FRD), and between local NED and WGS-84 around home.

Conventions (MODEL.md):
- position / velocity: NED = (x, -y, -z) of N-W-Up; FRD = (x, -y, -z) of F-L-U
- Euler: roll = phi, pitch = -theta, yaw = -psi (wrapped to [-pi, pi))
- body rates: rollspeed = p, pitchspeed = -q, yawspeed = -r; torques likewise
- rotation FRD -> NED = D R D with D = diag(1, -1, -1); for the quaternion (w, x, y, z)
  that is (w, x, -y, -z) (conjugation by a half turn about x)

Geodesy: NED is the tangent plane at home horizontally (exact WGS-84 via ECEF), and
altitude AMSL = home_alt - down (flat ground, as PX4 and ArduPilot SITL do), so the ground
plane z = 0 is at home altitude everywhere.
"""
from __future__ import annotations

import math

from sitl.api import VehicleState
from sitl.model.physics import quat_to_rotation  # noqa: F401 (re-export: R of a quaternion)
from sitl.model.physics import euler_to_quat  # noqa: F401 (ZYX Euler -> quaternion, any frame pair)

_PI = math.pi
_TWO_PI = 2.0 * math.pi

# WGS-84 ellipsoid.
WGS84_A = 6378137.0                 # [m] semi-major axis
WGS84_F = 1.0 / 298.257223563       # [1] flattening
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # [1] first eccentricity squared


def wrap_pi(a: float) -> float:
    """Angle [rad] to [-pi, pi)."""
    return (a + _PI) % _TWO_PI - _PI


# --- vectors ----------------------------------------------------------------------------
def nwu_to_ned(x: float, y: float, z: float):
    """Inertial vector N-W-Up -> NED (also NED -> N-W-Up: the map is its own inverse)."""
    return (x, -y, -z)


ned_to_nwu = nwu_to_ned


def flu_to_frd(x: float, y: float, z: float):
    """Body vector (velocity, rate, force, torque, specific force) F-L-U -> FRD (and back)."""
    return (x, -y, -z)


frd_to_flu = flu_to_frd


def torque_frd_to_flu(tx: float, ty: float, tz: float):
    """Body torque FRD -> F-L-U [N m] (what the controller hands to the mixer)."""
    return (tx, -ty, -tz)


# --- attitude ---------------------------------------------------------------------------
def quat_nwu_to_ned(qw: float, qx: float, qy: float, qz: float):
    """Quaternion (F-L-U -> N-W-Up) to (FRD -> NED), and back (an involution)."""
    return (qw, qx, -qy, -qz)


quat_ned_to_nwu = quat_nwu_to_ned


def euler_nwu_to_ned(phi: float, theta: float, psi: float):
    """Model Euler angles (R = Rz(psi) Ry(theta) Rx(phi)) -> (roll, pitch, yaw) NED/FRD."""
    return (phi, -theta, wrap_pi(-psi))


def euler_ned_to_nwu(roll: float, pitch: float, yaw: float):
    """(roll, pitch, yaw) NED/FRD -> model (phi, theta, psi), psi wrapped to [-pi, pi)."""
    return (roll, -pitch, wrap_pi(-yaw))


def quat_to_euler(qw: float, qx: float, qy: float, qz: float):
    """ZYX Euler angles (roll, pitch, yaw) [rad] of a unit quaternion, any right-handed pair
    of frames; pitch in [-pi/2, pi/2], yaw in [-pi, pi)."""
    r31 = 2.0 * (qx * qz - qw * qy)
    r32 = 2.0 * (qy * qz + qw * qx)
    r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
    r21 = 2.0 * (qx * qy + qw * qz)
    r11 = 1.0 - 2.0 * (qy * qy + qz * qz)
    return (math.atan2(r32, r33), -math.asin(max(-1.0, min(1.0, r31))),
            wrap_pi(math.atan2(r21, r11)))


def yaw_ned_to_psi(yaw: float) -> float:
    """NED heading [rad] (clockwise from north) -> model psi (counter-clockwise)."""
    return wrap_pi(-yaw)


# --- geodesy ----------------------------------------------------------------------------
def lla_to_ecef(lat_deg: float, lon_deg: float, h: float):
    """WGS-84 geodetic (deg, deg, m above the ellipsoid) -> ECEF [m]."""
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    s = math.sin(la)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
    c = (n + h) * math.cos(la)
    return (c * math.cos(lo), c * math.sin(lo), (n * (1.0 - WGS84_E2) + h) * s)


def ecef_to_lla(x: float, y: float, z: float):
    """ECEF [m] -> WGS-84 geodetic (lat deg, lon deg, h m); valid near the surface, away
    from the poles: Bowring's closed form (sub-millimetre for |h| < 10 km) refined by one
    fixed-point pass on latitude."""
    p = math.hypot(x, y)
    b = WGS84_A * (1.0 - WGS84_F)
    ep2 = WGS84_E2 / (1.0 - WGS84_E2)
    th = math.atan2(z * WGS84_A, p * b)
    st, ct = math.sin(th), math.cos(th)
    lat = math.atan2(z + ep2 * b * st * st * st, p - WGS84_E2 * WGS84_A * ct * ct * ct)
    s = math.sin(lat)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
    h = p / math.cos(lat) - n
    lat = math.atan2(z, p * (1.0 - WGS84_E2 * n / (n + h)))
    s = math.sin(lat)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
    h = p / math.cos(lat) - n
    return (math.degrees(lat), math.degrees(math.atan2(y, x)), h)


class Home:
    """WGS-84 origin of the local NED frame; alt_amsl_m [m] is the ground at home
    (treated as height above the ellipsoid; the geoid offset cancels in local use)."""

    def __init__(self, lat_deg: float, lon_deg: float, alt_amsl_m: float):
        self.lat_deg, self.lon_deg, self.alt_amsl = float(lat_deg), float(lon_deg), float(alt_amsl_m)
        la, lo = math.radians(self.lat_deg), math.radians(self.lon_deg)
        sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
        self._ecef = lla_to_ecef(self.lat_deg, self.lon_deg, self.alt_amsl)
        # Columns: east, north, up unit vectors in ECEF.
        self._east = (-so, co, 0.0)
        self._north = (-sl * co, -sl * so, cl)
        self._up = (cl * co, cl * so, sl)

    @classmethod
    def from_config(cls, cfg) -> "Home":
        return cls(cfg["home.home_lat"], cfg["home.home_lon"], cfg["home.home_alt"])

    def ned_to_lla(self, n: float, e: float, d: float):
        """Local NED [m] -> (lat_deg, lon_deg, alt_amsl [m])."""
        x0, y0, z0 = self._ecef
        ex, ey, ez = self._east
        nx, ny, nz = self._north
        lat, lon, _ = ecef_to_lla(x0 + e * ex + n * nx, y0 + e * ey + n * ny, z0 + e * ez + n * nz)
        return (lat, lon, self.alt_amsl - d)

    def lla_to_ned(self, lat_deg: float, lon_deg: float, alt_amsl: float):
        """(lat_deg, lon_deg, alt_amsl [m]) -> local NED [m]; exact inverse of ned_to_lla."""
        sx, sy, sz = lla_to_ecef(lat_deg, lon_deg, self.alt_amsl)
        x0, y0, z0 = self._ecef
        dx, dy, dz = sx - x0, sy - y0, sz - z0
        ux, uy, uz = self._up
        # Move along the local normal onto the tangent plane (where ned_to_lla starts).
        la, lo = math.radians(lat_deg), math.radians(lon_deg)
        mx, my, mz = math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)
        t = -(dx * ux + dy * uy + dz * uz) / (mx * ux + my * uy + mz * uz)
        dx, dy, dz = dx + t * mx, dy + t * my, dz + t * mz
        ex, ey, ez = self._east
        nx, ny, nz = self._north
        return (dx * nx + dy * ny + dz * nz, dx * ex + dy * ey + dz * ez, self.alt_amsl - alt_amsl)


# --- the model -> VehicleState bridge ---------------------------------------------------
def update_state(model, home: Home, out, t_us: int) -> None:
    """Fill every field of ``out`` (a `sitl.api.VehicleState`, NED/FRD) from ``model``
    (a `sitl.model.physics.Quadrotor`, model frames) at sim time t_us [us]."""
    (x, y, z), (vx, vy, vz), (qw, qx, qy, qz), (p, q, r), (ax, ay, az) = model.readout()
    out.t_us = t_us
    out.pos_ned = (x, -y, -z)
    out.v_ned = (vx, -vy, -vz)
    q_ned = (qw, qx, -qy, -qz)
    out.q_frd_ned = q_ned
    out.euler = quat_to_euler(*q_ned)
    out.omega_frd = (p, -q, -r)
    out.accel_frd = (ax, -ay, -az)
    out.lat_deg, out.lon_deg, out.alt_amsl = home.ned_to_lla(x, -y, -z)
    out.f_cmd = tuple(model.f_cmd)
    out.f_actual = tuple(model.f_actual)
    out.lam = tuple(model.lam)
    out.on_ground = model.on_ground


class LiveState(VehicleState):
    """The `VehicleState` a `Vehicle` refreshes every physics tick (`refresh`), with the
    same values as `update_state` gives. What the 1 kHz loop needs (t_us, pos_ned,
    q_frd_ned, omega_frd, motors, on_ground) is set at once from the model's `snapshot()`;
    v_ned, euler, accel_frd and lat/lon/alt are computed from that snapshot (an immutable
    state tuple) on their first read after a refresh: their readers (outer loop, 50 Hz
    streams, logs) are far slower than the tick. Assigning a field sets it until the next
    refresh. Any model with the read API of `sitl.model.physics.Quadrotor` will do."""

    # class defaults: nothing is pending until the first refresh
    _v_stale = _e_stale = _a_stale = _g_stale = False
    _s = None
    _fa = (0.0, 0.0, 0.0, 0.0)
    _og = True

    def bind(self, model, home: Home) -> "LiveState":
        self._model, self._home = model, home
        return self

    def refresh(self, t_us: int) -> None:
        """Take the model's state at sim time t_us [us] (NED/FRD as `update_state`)."""
        m = self._model
        # m.snapshot(), not a bound method kept on self: CPython 3.11 specialises a method
        # call on the model, not the call of an attribute holding a bound method
        self._s, (x, y, z, qw, qx, qy, qz, _, _, _, p, q, r) = m.snapshot()
        self.t_us = t_us
        self.pos_ned = (x, -y, -z)
        self.q_frd_ned = (qw, qx, -qy, -qz)
        self.omega_frd = (p, -q, -r)
        self.f_cmd = tuple(m.f_cmd)
        self._fa = fa = tuple(m.f_actual)
        self.f_actual = fa
        self.lam = tuple(m.lam)
        self._og = og = m.on_ground
        self.on_ground = og
        self._v_stale = self._e_stale = self._a_stale = self._g_stale = True

    # --- derived on demand
    @property
    def v_ned(self):
        if self._v_stale:
            self._v_stale = False
            vx, vy, vz = self._model.v_nwu_of(self._s)
            self._v_ned = (vx, -vy, -vz)
        return self._v_ned

    @v_ned.setter
    def v_ned(self, value):
        self._v_stale = False
        self._v_ned = value

    @property
    def euler(self):
        if self._e_stale:
            self._e_stale = False
            self._euler = quat_to_euler(*self.q_frd_ned)
        return self._euler

    @euler.setter
    def euler(self, value):
        self._e_stale = False
        self._euler = value

    @property
    def accel_frd(self):
        if self._a_stale:
            self._a_stale = False
            ax, ay, az = self._model.specific_force_of(self._s, self._fa, self._og)
            self._accel = (ax, -ay, -az)
        return self._accel

    @accel_frd.setter
    def accel_frd(self, value):
        self._a_stale = False
        self._accel = value

    def _geo(self):
        if self._g_stale:
            self._g_stale = False
            self._lat, self._lon, self._alt = self._home.ned_to_lla(*self.pos_ned)

    @property
    def lat_deg(self):
        self._geo()
        return self._lat

    @lat_deg.setter
    def lat_deg(self, value):
        self._geo()
        self._lat = value

    @property
    def lon_deg(self):
        self._geo()
        return self._lon

    @lon_deg.setter
    def lon_deg(self, value):
        self._geo()
        self._lon = value

    @property
    def alt_amsl(self):
        self._geo()
        return self._alt

    @alt_amsl.setter
    def alt_amsl(self, value):
        self._geo()
        self._alt = value


def place_ned(model, n: float, e: float, yaw_ned: float = 0.0) -> None:
    """Put ``model`` on the ground at local NED (n, e) [m] with NED heading yaw_ned [rad]."""
    model.place(n, -e, yaw_ned_to_psi(yaw_ned))
