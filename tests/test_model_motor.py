"""Rotor model (lag, eq. 39/43, d = C_Q r / C_T), command limits and Lambda faults."""
import dataclasses
import math

import pytest

from sitl.api import VehicleState
from sitl.config import load_config
from sitl.model import frames
from sitl.model.airframe import Airframe
from sitl.model.physics import Quadrotor
from sitl.model.simplified import SimplifiedQuadrotor

AF = Airframe()
HOVER = AF.m * AF.g / 4


def airborne(af=AF, cls=Quadrotor, f=HOVER):
    quad = cls(af)
    quad.set_state(pos_nwu=(0.0, 0.0, 100.0), f_rotor=(f,) * 4)
    return quad


def test_rotor_coefficients_tie_to_d():
    af = Airframe.from_config(load_config())
    assert af.k_f == pytest.approx(af.c_t * af.rho * af.disc_area * af.radius ** 2)
    assert af.k_q / af.k_f == pytest.approx(af.d, rel=1e-6)  # d = C_Q r / C_T
    w_hover = math.sqrt(HOVER / af.k_f)
    assert 300 < w_hover < 800  # a plausible 8-inch propeller speed [rad/s]
    assert af.omega_max == pytest.approx(math.sqrt(2) * w_hover)


@pytest.mark.parametrize("cls", [Quadrotor, SimplifiedQuadrotor])
def test_first_order_lag(cls):
    quad = airborne(cls=cls)
    w0 = quad.rotor_speed[0]
    f_new = 1.5 * HOVER
    wc = math.sqrt(f_new / AF.k_f)
    for n in range(1, 101):
        quad.step((f_new, f_new, f_new, f_new), 0.001)
        expect = wc + (w0 - wc) * math.exp(-n * 0.001 / AF.tau_motor)
        # RK4's local error on exp(-x) is x^5 / 120 (x = dt / tau = 0.05)
        bound = n * 0.05 ** 5 / 120 * abs(w0 - wc)
        assert abs(quad.rotor_speed[0] - expect) <= 1.01 * bound
        assert quad.f_actual[2] == pytest.approx(AF.k_f * quad.rotor_speed[2] ** 2, rel=1e-12)
    assert quad.f_actual[0] == pytest.approx(f_new, rel=5e-3)  # 5 tau: within e^-5 of the step
    assert quad.f_cmd == [f_new] * 4


def test_yaw_torque_from_rotor_speeds_is_cq_law():
    """tau_r = sum +-C_Q rho A r^3 w_i |w_i| (eq. 43) = d (f1 - f2 + f3 - f4)."""
    quad = airborne()
    cmds = (1.3, 0.9, 1.1, 1.0)
    for _ in range(300):
        quad.step(cmds, 0.001)
    w = quad.rotor_speed
    tau_cq = AF.k_q * (w[0] * abs(w[0]) - w[1] * abs(w[1]) + w[2] * abs(w[2]) - w[3] * abs(w[3]))
    assert quad.propulsion()[3] == pytest.approx(tau_cq, rel=1e-6)


@pytest.mark.parametrize("rotor", [True, False])
def test_command_clamped_to_0_fmax(rotor):
    quad = airborne(dataclasses.replace(AF, rotor_model=rotor))
    quad.step((-1.0, 99.0, math.nan, 1.0), 0.001)
    assert quad.f_cmd == [0.0, AF.f_max, 0.0, 1.0]
    assert all(0.0 <= f <= AF.f_max for f in quad.f_actual)


def test_direct_thrust_form_applies_lambda_at_once():
    af = dataclasses.replace(AF, rotor_model=False)
    quad = airborne(af)
    quad.set_lambda(1, 0.5)
    quad.set_lambda(3, 0.0)  # motor off
    quad.step((1.0, 1.0, 1.0, 1.0), 0.001)
    assert quad.f_actual == [0.5, 1.0, 0.0, 1.0]
    assert quad.lam == [0.5, 1.0, 0.0, 1.0]
    quad.set_lambda(1, 1.0)
    quad.step((1.0, 1.0, 1.0, 1.0), 0.001)
    assert quad.f_actual == [1.0, 1.0, 0.0, 1.0]


@pytest.mark.parametrize("cls", [Quadrotor, SimplifiedQuadrotor])
def test_rotor_model_lambda_scales_thrust_of_each_rotor(cls):
    quad = airborne(cls=cls)
    quad.set_lambda(2, 0.3)
    quad.set_lambda(4, 0.0)
    quad.step((HOVER,) * 4, 0.001)
    # the speed holds (command unchanged), the effectiveness drops at once
    assert quad.f_actual[0] == pytest.approx(HOVER, rel=1e-12)
    assert quad.f_actual[1] == pytest.approx(0.3 * HOVER, rel=1e-12)
    assert quad.f_actual[3] == 0.0
    st = VehicleState()
    frames.update_state(quad, frames.Home(0, 0, 0), st, 1000)
    assert st.lam == (1.0, 0.3, 1.0, 0.0)
    assert st.f_cmd == (HOVER,) * 4
    assert st.f_actual[1] == pytest.approx(0.3 * HOVER)


def test_motor_loss_makes_the_vehicle_yaw_and_roll():
    """Losing M4 (left, CCW): roll left (negative p, the right side keeps lifting) and a
    net CW-rotor torque: positive r (counter-clockwise)."""
    quad = airborne(dataclasses.replace(AF, rotor_model=False))
    quad.set_lambda(4, 0.0)
    for _ in range(50):
        quad.step((HOVER,) * 4, 0.001)
    p, q, r = quad.omega_b
    assert p < 0.0 and r > 0.0
