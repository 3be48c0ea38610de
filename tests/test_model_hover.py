"""Hover and the basic interface of the model (MODEL.md check 1, interfaces.md)."""
import math

import pytest

from sitl.api import VehicleState
from sitl.config import load_config
from sitl.model import frames
from sitl.model.mixer import Mixer
from sitl.model.physics import Quadrotor
from sitl.model.plant import plant_from_config
from sitl.model.simplified import SimplifiedQuadrotor


@pytest.fixture(params=["full", "simplified"])
def quad(request):
    cfg = load_config(overrides={"physics": {"model": request.param}})
    return plant_from_config(cfg)


def test_from_config_picks_the_model(quad):
    cfg = load_config(overrides={"physics": {"model": "simplified"}})
    assert isinstance(plant_from_config(cfg), SimplifiedQuadrotor)
    assert type(plant_from_config(load_config())) is Quadrotor
    assert quad.m == 0.5 and quad.l == 0.255 and quad.d == 2.4e-3 and quad.g == 9.81
    assert quad.f_max == pytest.approx(2.4525)


def test_hover_derivative_is_zero(quad):
    f = quad.m * quad.g / 4.0
    quad.set_state(pos_nwu=(1.0, 2.0, 10.0), f_rotor=(f, f, f, f))
    assert max(abs(x) for x in quad.derivative()) < 1e-12


def test_hover_holds_in_flight_via_mixer(quad):
    f_hover = quad.m * quad.g / 4.0
    quad.set_state(pos_nwu=(0.0, 0.0, 10.0), f_rotor=(f_hover,) * 4)
    mix = Mixer(quad.l, quad.d)
    f = mix.allocate(quad.m * quad.g, 0.0, 0.0, 0.0)
    assert f == pytest.approx((f_hover,) * 4, abs=1e-15)
    for _ in range(2000):
        quad.step(f, 0.001)
    assert quad.pos_nwu == pytest.approx((0.0, 0.0, 10.0), abs=1e-9)
    assert not quad.on_ground
    st = VehicleState()
    home = frames.Home(47.397742, 8.545594, 488.0)
    frames.update_state(quad, home, st, 2_000_000)
    assert st.pos_ned == pytest.approx((0.0, 0.0, -10.0), abs=1e-9)
    assert st.alt_amsl == pytest.approx(498.0, abs=1e-9)
    assert st.lat_deg == pytest.approx(47.397742, abs=1e-12)
    assert st.accel_frd == pytest.approx((0.0, 0.0, -quad.g), abs=1e-9)
    assert st.f_actual == pytest.approx((f_hover,) * 4, rel=1e-9)
    assert st.lam == (1.0, 1.0, 1.0, 1.0) and st.on_ground is False and st.t_us == 2_000_000


def test_on_ground_at_rest_reads_gravity(quad):
    quad.place(3.0, -4.0, 0.5)
    st = VehicleState()
    frames.update_state(quad, frames.Home(0.0, 0.0, 0.0), st, 0)
    assert st.on_ground
    assert st.accel_frd == pytest.approx((0.0, 0.0, -quad.g), abs=1e-12)
    assert st.pos_ned == pytest.approx((3.0, 4.0, 0.0), abs=1e-12)
    assert st.euler[2] == pytest.approx(-0.5, abs=1e-12)


def test_torque_frd_to_flu():
    assert frames.torque_frd_to_flu(1.0, 2.0, 3.0) == (1.0, -2.0, -3.0)


def test_set_lambda_validates_and_applies_next_step(quad):
    quad.set_lambda(2, 0.25)
    assert quad.lam == [1.0, 1.0, 1.0, 1.0]
    quad.step((0.1, 0.1, 0.1, 0.1), 0.001)
    assert quad.lam == [1.0, 0.25, 1.0, 1.0]
    for bad in ((0, 0.5), (5, 0.5), (1, -0.1), (1, 1.5), (1, math.nan)):
        with pytest.raises(ValueError):
            quad.set_lambda(*bad)


@pytest.mark.parametrize("on_ground", [False, True])
def test_readout_equals_the_properties(quad, on_ground):
    # on the ground 1 % below the weight: at exactly the weight (to rounding) it lifts off
    # by 1e-21 m or not, as the integrator's rounding has it
    f = quad.m * quad.g / 4 * (0.99 if on_ground else 1.0)
    quad.set_state(pos_nwu=(1.0, -2.0, 0.0 if on_ground else 5.0),
                   quat=(0.9, 0.1, -0.2, 0.3), v_b=(1.0, 0.5, -0.2), omega_b=(0.2, -0.1, 0.4),
                   f_rotor=(f * 1.1, f, f * 0.9, f))
    quad.step((f * 1.1, f, f * 0.9, f), 0.001)
    props = (quad.pos_nwu, quad.v_nwu, quad.quat, quad.omega_b, quad.specific_force_b)
    for a, b in zip(quad.readout(), props):
        assert a == pytest.approx(b, abs=1e-12)
    assert quad.on_ground == on_ground
