"""Wind (sitl/model/wind.py): the wind-input equations step bit-identically to reference
RK4; still air is the old step; the hover tilt in a steady wind is the drag equilibrium;
the Dryden turbulence has the MIL-F-8785C RMS and correlation lengths; gusts have the
1-cos shape; SIM_WIND_* are followed in flight and refused out of range."""
import math
import random

import numpy as np
import pytest

from sitl.config import load_config
from sitl.model import rk4
from sitl.model.airframe import Airframe
from sitl.model.batch import reference_step, rotor_stages
from sitl.model.dynamics import compile_propulsion, full_equations, simplified_equations
from sitl.model.wind import Wind, dryden_scales
from sitl.vehicle import Vehicle
from tests.flight_helpers import run_for

AF = (Airframe.from_config(load_config()), Airframe(r_g=(0.01, -0.02, 0.03), ixy=1e-4))


@pytest.mark.parametrize("eqs", [full_equations, simplified_equations])
def test_wind_step_is_bit_identical_to_reference_rk4(eqs):
    rng = random.Random(13)
    for af in AF[:1] if eqs is simplified_equations else AF:
        eq = eqs(af, wind=True)
        fused, direct, ref = rk4.make_step(eq, True), rk4.make_step(eq, False), reference_step(eq)
        prop = compile_propulsion(eq)
        for _ in range(300):
            if eqs is simplified_equations:
                s = tuple(rng.uniform(-3, 3) for _ in range(6)) + tuple(
                    rng.uniform(-1.2, 1.2) for _ in range(3)) + tuple(
                    rng.uniform(-3, 3) for _ in range(3))
            else:
                q = [rng.uniform(-1, 1) for _ in range(4)]
                n = math.sqrt(sum(c * c for c in q))
                s = tuple([rng.uniform(-9, 9) for _ in range(3)] + [c / n for c in q]
                          + [rng.uniform(-5, 5) for _ in range(6)])
            wind = tuple(rng.uniform(-15, 15) for _ in range(3))
            a = [rng.uniform(0, 1200) for _ in range(4)]
            w = [rng.uniform(0, 1200) for _ in range(4)]
            k = [rng.uniform(0, 1e-5) for _ in range(4)]
            stages, _ = rotor_stages(0.001 / 0.02, np.array(a), np.array(w))
            props = [prop(*(np.array(k) * b * b)) for b in stages]
            s_new, _ = fused(s, 0.001, 0.02, *a, *w, *k, *wind)
            assert s_new == tuple(ref(np.array(s), 0.001, props, wind))
            f = [ki * 1e6 for ki in k]
            assert direct(s, 0.001, *f, *wind) == tuple(ref(np.array(s), 0.001, [prop(*f)] * 4,
                                                            wind))


def test_zero_wind_keeps_the_still_air_step_and_the_model_state():
    v = Vehicle(load_config())
    assert not v.wind.on and v.model.wind_nwu is None and v.wind_ned == (0.0, 0.0, 0.0)
    v.params.set("SIM_WIND_SPD", 5.0)
    v.tick()
    assert v.model.wind_nwu is not None
    v.params.set("SIM_WIND_SPD", 0.0)
    v.tick()
    v.tick()
    assert v.model.wind_nwu is None and not v.wind.on and v.wind_ned == (0.0, 0.0, 0.0)


def _hover_in_wind(speed, direction, model="full"):
    cfg = load_config(overrides={"physics": {"model": model}})
    v = Vehicle(cfg)
    v.commander.arm()
    v.commander.takeoff(10.0)
    run_for(v, 8.0)
    assert v.params.set("SIM_WIND_SPD", speed) is None
    assert v.params.set("SIM_WIND_DIR", direction) is None
    run_for(v, 25.0)
    tilts = []
    for _ in range(200):
        run_for(v, 0.01)
        r, p, _ = v.state.euler
        tilts.append(math.acos(math.cos(r) * math.cos(p)))
    return v, sum(tilts) / len(tilts)


@pytest.mark.parametrize("model", ["full", "simplified"])
def test_hover_tilt_in_steady_wind_is_the_drag_equilibrium(model):
    v, tilt = _hover_in_wind(8.0, 270.0, model)
    af = v.model.af
    expect = math.atan(af.k_t * 8.0 / (af.m * af.g))
    assert abs(math.degrees(tilt - expect)) < 0.5, (math.degrees(tilt), math.degrees(expect))
    # from the west: the air moves east; the vehicle leans into it (roll left, negative)
    assert v.wind_ned == pytest.approx((0.0, 8.0, 0.0), abs=1e-9)
    assert v.state.euler[0] < 0.0
    assert math.hypot(*v.state.pos_ned[:2]) < 0.5     # it holds its position


def _dryden(seed, dt=0.01, t_s=600.0, h=10.0, v_air=20.0, w20=15.4):
    w = Wind(seed)
    w.set_steady(v_air, 0.0)     # from the north at v_air: u along north
    w.set_turbulence(w20)
    n = int(t_s / dt)
    out = np.empty((n, 3))
    for k in range(n):
        out[k] = w.sample(int(k * dt * 1e6), dt, h, (0.0, 0.0, 0.0))
    return out - np.array(w.steady_ned)


def _e_fold_length(x, dt, v_air, frac):
    """Path length [m] at which the autocorrelation falls to 1/e, divided by ``frac`` (the
    1/e point as a fraction of L: 1 longitudinal, 0.625 transverse Dryden)."""
    x = x - x.mean()
    n = len(x)
    f = np.fft.rfft(x, 2 * n)
    r = np.fft.irfft(f * np.conj(f))[:n // 4] / np.arange(n, n - n // 4, -1)
    r = r / r[0]
    k = int(np.argmax(r < math.exp(-1.0)))
    kk = k - 1 + (r[k - 1] - math.exp(-1.0)) / (r[k - 1] - r[k])
    return kk * dt * v_air / frac


def test_dryden_rms_and_correlation_length_of_a_10_min_sample():
    l_uv, l_w, s_uv, s_w = dryden_scales(10.0, 15.4)
    # MIL-F-8785C at 10 m (32.8 ft): L_w = h, sigma_w = 0.1 W20
    assert l_w == pytest.approx(10.0) and s_w == pytest.approx(1.54)
    assert l_uv == pytest.approx(10.0 / (0.177 + 0.000823 * 10.0 / 0.3048) ** 1.2)
    x = _dryden(1)
    rms = x.std(axis=0)
    for got, want in zip(rms, (s_uv, s_uv, s_w)):
        assert abs(got / want - 1.0) < 0.10, (rms, s_uv, s_w)
    lw = _e_fold_length(x[:, 2], 0.01, 20.0, 0.625)
    assert abs(lw / l_w - 1.0) < 0.10, lw
    # u and v: L_uv / V = 3.4 s is long for a 10 min record; their mean over 4 records
    lu = np.mean([_e_fold_length(_dryden(s)[:, 0], 0.01, 20.0, 1.0) for s in range(4)])
    lv = np.mean([_e_fold_length(_dryden(s)[:, 1], 0.01, 20.0, 0.625) for s in range(4)])
    assert abs(lu / l_uv - 1.0) < 0.10 and abs(lv / l_uv - 1.0) < 0.10, (lu, lv, l_uv)


def test_dryden_is_seeded_and_deterministic():
    a, b, c = _dryden(3, t_s=5.0), _dryden(3, t_s=5.0), _dryden(4, t_s=5.0)
    assert (a == b).all() and not (a == c).all()


def test_gust_is_one_minus_cosine():
    w = Wind()
    w.gust(1_000_000, (0.0, 6.0, 0.0), rise_s=2.0, hold_s=1.0)
    at = {t: w.sample(int(t * 1e6), 0.001, 10.0, (0, 0, 0))[1] for t in
          (0.5, 1.0, 2.0, 3.0, 3.5, 4.0, 5.0, 6.0, 6.5)}
    assert at[0.5] == 0.0 and at[1.0] == 0.0
    assert at[2.0] == pytest.approx(3.0) and at[3.0] == pytest.approx(6.0)
    assert at[3.5] == pytest.approx(6.0) and at[4.0] == pytest.approx(6.0)
    assert at[5.0] == pytest.approx(3.0)
    assert at[6.5] == 0.0 and not w.gusts


def test_wind_params_refused_out_of_range_change_nothing():
    v = Vehicle(load_config())
    for name, bad in (("SIM_WIND_SPD", -1.0), ("SIM_WIND_SPD", 51.0), ("SIM_WIND_DIR", 361.0),
                      ("SIM_WIND_DIR_Z", 91.0), ("SIM_WIND_TURB", -0.5),
                      ("SIM_WIND_SPD", float("nan"))):
        assert v.params.set(name, bad) is not None
    assert v.params["SIM_WIND_SPD"] == 0.0 and not v.wind.on


def test_wind_from_config_params_and_section():
    cfg = load_config(overrides={"params": {"SIM_WIND_SPD": 4.0, "SIM_WIND_DIR": 0.0,
                                            "SIM_WIND_DIR_Z": 30.0},
                                 "wind": {"seed": 5}})
    v = Vehicle(cfg)
    assert v.wind.on
    assert v.wind.steady_ned == pytest.approx((-4.0 * math.cos(math.radians(30)), 0.0, -2.0))


def test_wind_estimate_follows_a_steady_wind():
    """WIND_COV's source: the drag-model estimate, in hover in a steady 6 m/s wind from
    the south-west, within 0.5 m/s of the truth."""
    v = Vehicle(load_config())
    v.commander.arm()
    v.commander.takeoff(10.0)
    run_for(v, 6.0)
    v.params.set("SIM_WIND_SPD", 6.0)
    v.params.set("SIM_WIND_DIR", 225.0)
    for _ in range(200):       # sampled at 10 Hz, as a stream would
        run_for(v, 0.1)
        (wn, we, wd), var_h, _ = v.wind_estimate()
    tn, te, _ = v.wind_ned
    assert math.hypot(wn - tn, we - te) < 0.5, ((wn, we), (tn, te))
    assert tn > 4.0 and te > 4.0 and var_h < 0.5


def test_gusts_from_the_config_section():
    cfg = load_config(overrides={"wind": {"gusts": [[1.0, 6.0, 270.0, 0.5, 0.5]]}})
    v = Vehicle(cfg)
    assert v.wind.on
    run_for(v, 0.9)
    assert v.wind_ned == (0.0, 0.0, 0.0)
    run_for(v, 0.7)       # t = 1.6 s: rise over, holding
    assert v.wind_ned == pytest.approx((0.0, 6.0, 0.0), abs=1e-9)
    run_for(v, 1.5)       # t = 3.1 s: over
    assert v.wind_ned == (0.0, 0.0, 0.0) and v.model.wind_nwu is None
    with pytest.raises(ValueError):
        Vehicle(load_config(overrides={"wind": {"gusts": [[1.0, 6.0, 270.0, 0.0, 0.5]]}}))


def test_gust_on_demand_from_the_sim_wind_gust_parameters():
    """SIM_WIND_G_SPD starts a 1-cos gust at once (every set, the same value too),
    shaped by SIM_WIND_G_DIR/_RISE/_HOLD; refused out of range with nothing changed."""
    v = Vehicle(load_config())
    run_for(v, 1.0)
    for name, val in (("SIM_WIND_G_DIR", 90.0), ("SIM_WIND_G_RISE", 0.5),
                      ("SIM_WIND_G_HOLD", 1.0), ("SIM_WIND_G_SPD", 5.0)):
        assert v.params.set(name, val) is None
    assert v.wind.on
    run_for(v, 0.25)                       # half the rise: 1-cos at pi/2 = half the peak
    assert v.wind_ned == pytest.approx((0.0, -2.5, 0.0), abs=0.05)   # from the east
    run_for(v, 0.5)
    assert v.wind_ned == pytest.approx((0.0, -5.0, 0.0), abs=1e-9)
    run_for(v, 1.5)                        # 2 x rise + hold = 2 s: over, still air again
    assert v.wind_ned == (0.0, 0.0, 0.0) and v.model.wind_nwu is None
    assert v.params.set("SIM_WIND_G_SPD", 5.0) is None     # the same value: again
    run_for(v, 1.0)
    assert v.wind_ned == pytest.approx((0.0, -5.0, 0.0), abs=1e-9)
    assert v.params.set("SIM_WIND_G_SPD", 80.0) is not None          # out of range
    assert v.params.set("SIM_WIND_G_RISE", 0.0) is not None
    assert v.params["SIM_WIND_G_SPD"] == 5.0 and v.params["SIM_WIND_G_RISE"] == 0.5


def test_gust_scenario_action_sets_the_shape_then_the_speed(tmp_path):
    from sitl.scenario.schema import ScenarioError, load_scenario
    good = tmp_path / "s.yaml"
    good.write_text("timeline:\n  - arm: true\n"
                    "  - gust: {speed: 6, direction: 270, rise: 1.5}\n")
    args = load_scenario(good).timeline[1].args
    assert list(args["values"].items()) == [("SIM_WIND_G_DIR", 270.0),
                                            ("SIM_WIND_G_RISE", 1.5),
                                            ("SIM_WIND_G_SPD", 6.0)]
    for bad in ("gust: {direction: 90}", "gust: {speed: 99}", "gust: {speed: 5, gusty: 1}",
                "gust: {speed: 5, rise: 0}"):
        p = tmp_path / "b.yaml"
        p.write_text(f"timeline:\n  - {bad}\n")
        with pytest.raises(ScenarioError):
            load_scenario(p)
