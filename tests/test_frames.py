"""sitl.model.frames: N-W-Up/F-L-U <-> NED/FRD, Euler and quaternion helpers, WGS-84."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sitl.api import VehicleState
from sitl.model import frames
from sitl.model.airframe import Airframe
from sitl.model.physics import Quadrotor, euler_to_quat, quat_to_rotation, rotation_to_euler

D = np.diag([1.0, -1.0, -1.0])
num = st.floats(-1e4, 1e4, allow_nan=False)
angle = st.floats(-10.0, 10.0, allow_nan=False)
quat = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(
    lambda q: sum(c * c for c in q) > 1e-3).map(lambda q: tuple(np.array(q) / np.linalg.norm(q)))


@given(num, num, num)
def test_vector_round_trips(x, y, z):
    assert frames.ned_to_nwu(*frames.nwu_to_ned(x, y, z)) == (x, y, z)
    assert frames.frd_to_flu(*frames.flu_to_frd(x, y, z)) == (x, y, z)
    assert frames.nwu_to_ned(x, y, z) == (x, -y, -z)
    assert frames.torque_frd_to_flu(x, y, z) == (x, -y, -z)


@given(quat)
def test_rotation_is_orthonormal_and_ned_is_DRD(q):
    R = np.array(quat_to_rotation(*q))
    assert np.abs(R @ R.T - np.eye(3)).max() < 1e-14
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    q_ned = frames.quat_nwu_to_ned(*q)
    assert np.abs(np.array(quat_to_rotation(*q_ned)) - D @ R @ D).max() < 1e-14
    assert frames.quat_ned_to_nwu(*q_ned) == tuple(q)


@given(quat)
def test_euler_at_the_boundary(q):
    """roll = phi, pitch = -theta, yaw = -psi: the Euler angles of D R D."""
    phi, theta, psi = rotation_to_euler(quat_to_rotation(*q))
    if abs(abs(theta) - math.pi / 2) < 1e-4:
        return  # gimbal lock: roll and yaw are not separable
    expect = frames.euler_nwu_to_ned(phi, theta, psi)
    got = frames.quat_to_euler(*frames.quat_nwu_to_ned(*q))
    for a, b in zip(got, expect):
        assert abs(frames.wrap_pi(a - b)) < 1e-9
    assert frames.euler_ned_to_nwu(*expect)[1] == pytest.approx(theta)


@given(angle, st.floats(-1.5, 1.5), angle)
def test_euler_quaternion_round_trip(roll, pitch, yaw):
    q = frames.euler_to_quat(roll, pitch, yaw)
    assert sum(c * c for c in q) == pytest.approx(1.0, abs=1e-14)
    r2, p2, y2 = frames.quat_to_euler(*q)
    assert abs(frames.wrap_pi(r2 - roll)) < 1e-9
    assert p2 == pytest.approx(pitch, abs=1e-9)
    assert abs(frames.wrap_pi(y2 - yaw)) < 1e-9
    # independently of any quaternion code: R(q) == Rz(yaw) Ry(pitch) Rx(roll)
    c, s = math.cos, math.sin
    rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
    ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
    rz = np.array([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]])
    assert np.abs(np.array(quat_to_rotation(*q)) - rz @ ry @ rx).max() < 1e-12


@given(st.floats(-1e3, 1e3, allow_nan=False))
def test_wrap_pi_range(a):
    w = frames.wrap_pi(a)
    assert -math.pi <= w < math.pi
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)


def test_update_state_is_consistent_along_a_trajectory():
    quad = Quadrotor(Airframe())
    h = quad.m * quad.g / 4
    quad.set_state(pos_nwu=(5.0, 3.0, 20.0), quat=euler_to_quat(0.1, 0.2, 0.5),
                   v_b=(2.0, 1.0, -0.5), omega_b=(0.3, -0.2, 0.4), f_rotor=(h,) * 4)
    home = frames.Home(47.0, 8.0, 400.0)
    a, b = VehicleState(), VehicleState()
    frames.update_state(quad, home, a, 0)
    quad.step((h * 1.02, h, h * 0.98, h), 1e-3)
    frames.update_state(quad, home, b, 1000)
    # velocity is the rate of position, in NED
    v_fd = (np.array(b.pos_ned) - np.array(a.pos_ned)) / 1e-3
    assert np.allclose(v_fd, (np.array(a.v_ned) + np.array(b.v_ned)) / 2, atol=1e-5)
    # the FRD body velocity rotated by q_frd_ned is v_ned
    R = np.array(quat_to_rotation(*b.q_frd_ned))
    assert np.allclose(R @ np.array(frames.flu_to_frd(*quad.v_b)), b.v_ned, atol=1e-12)
    # body rates: the NED Euler rates follow from omega_frd (eq. 12 in the FRD frame)
    roll, pitch, _ = b.euler
    p, q, r = b.omega_frd
    yaw_rate = (q * math.sin(roll) + r * math.cos(roll)) / math.cos(pitch)
    assert frames.wrap_pi(b.euler[2] - a.euler[2]) / 1e-3 == pytest.approx(yaw_rate, rel=1e-2)
    assert b.alt_amsl == pytest.approx(400.0 - b.pos_ned[2], abs=1e-9)
    assert (b.lat_deg, b.lon_deg) == pytest.approx(home.ned_to_lla(*b.pos_ned)[:2], abs=1e-12)


def test_heading_sign_and_place_ned():
    quad = Quadrotor(Airframe())
    frames.place_ned(quad, 10.0, 20.0, math.radians(90.0))  # facing east
    st_ = VehicleState()
    frames.update_state(quad, frames.Home(0, 0, 0), st_, 0)
    assert st_.pos_ned == pytest.approx((10.0, 20.0, 0.0))
    assert st_.euler[2] == pytest.approx(math.radians(90.0))
    # body x (forward) points east in NED
    R = np.array(quat_to_rotation(*st_.q_frd_ned))
    assert np.allclose(R @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)


def test_free_fall_reads_zero_specific_force():
    quad = Quadrotor(Airframe(k_t=0.0, rotor_model=False))
    quad.set_state(pos_nwu=(0, 0, 50.0), quat=euler_to_quat(0.3, -0.2, 1.0))
    quad.step((0.0,) * 4, 1e-3)
    st_ = VehicleState()
    frames.update_state(quad, frames.Home(0, 0, 0), st_, 0)
    assert np.allclose(st_.accel_frd, 0.0, atol=1e-12)


# --- geodesy ---------------------------------------------------------------------------
A, F = 6378137.0, 1 / 298.257223563
E2 = F * (2 - F)


def ecef(lat, lon, h):
    """Textbook WGS-84 geodetic -> ECEF, written independently of the module."""
    la, lo = np.radians(lat), np.radians(lon)
    n = A / np.sqrt(1 - E2 * np.sin(la) ** 2)
    return np.array([(n + h) * np.cos(la) * np.cos(lo), (n + h) * np.cos(la) * np.sin(lo),
                     (n * (1 - E2) + h) * np.sin(la)])


homes = st.tuples(st.floats(-80, 80), st.floats(-180, 180), st.floats(-100, 4000))
local = st.tuples(st.floats(-3500, 3500), st.floats(-3500, 3500), st.floats(-500, 100))


@settings(max_examples=300, deadline=None)
@given(homes, local)
def test_ned_lla_round_trip(home, ned):
    h = frames.Home(*home)
    back = h.lla_to_ned(*h.ned_to_lla(*ned))
    assert np.abs(np.array(back) - ned).max() < 1e-6


@settings(max_examples=300, deadline=None)
@given(homes, local)
def test_ned_to_lla_is_true_distance_and_direction_within_1cm(home, ned):
    """The surface point reported for (n, e) lies sqrt(n^2 + e^2) from home in the
    direction atan2(e, n) of the home tangent plane, to < 1 cm (r <= 5 km)."""
    h = frames.Home(*home)
    lat, lon, alt = h.ned_to_lla(*ned)
    assert alt == pytest.approx(home[2] - ned[2], abs=1e-9)
    d = ecef(lat, lon, home[2]) - ecef(home[0], home[1], home[2])
    la, lo = np.radians(home[0]), np.radians(home[1])
    east = np.array([-np.sin(lo), np.cos(lo), 0.0])
    north = np.array([-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)])
    r = math.hypot(ned[0], ned[1])
    assert abs(np.linalg.norm(d) - r) < 0.01
    horiz = np.array([d @ north, d @ east])
    if r > 1.0:
        horiz *= r / np.linalg.norm(horiz)
    assert np.abs(horiz - np.array(ned[:2])).max() < 0.01


def test_meridian_arc_5km_north():
    """5 km north along the meridian, checked against the meridian-arc integral at the
    home height (radius of curvature M + h)."""
    h = frames.Home(47.397742, 8.545594, 488.0)
    lat, lon, _ = h.ned_to_lla(5000.0, 0.0, 0.0)
    assert lon == pytest.approx(8.545594, abs=1e-12)
    phi = np.linspace(math.radians(47.397742), math.radians(lat), 2001)
    m = A * (1 - E2) / (1 - E2 * np.sin(phi) ** 2) ** 1.5 + 488.0
    arc = np.trapezoid(m, phi)
    assert arc == pytest.approx(5000.0, abs=0.01)


@given(st.floats(-89, 89), st.floats(-180, 180), st.floats(-500, 10000))
def test_ecef_round_trip(lat, lon, h):
    la, lo, hh = frames.ecef_to_lla(*frames.lla_to_ecef(lat, lon, h))
    assert la == pytest.approx(lat, abs=1e-10)
    assert abs(frames.wrap_pi(math.radians(lo - lon))) < 1e-11
    assert hh == pytest.approx(h, abs=1e-5)
    assert np.allclose(frames.lla_to_ecef(lat, lon, h), ecef(lat, lon, h), rtol=0, atol=1e-6)


def test_home_from_config():
    from sitl.config import load_config
    h = frames.Home.from_config(load_config())
    assert (h.lat_deg, h.lon_deg, h.alt_amsl) == (47.397742, 8.545594, 488.0)
    assert h.ned_to_lla(0.0, 0.0, 0.0) == pytest.approx((47.397742, 8.545594, 488.0), abs=1e-12)
