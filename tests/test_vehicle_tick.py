"""Vehicle wiring: identity, time, home per spawn offset, faults reaching the model on the
next step, configurable loop rates, events, determinism."""
import math

from sitl.config import load_config
from sitl.vehicle import Vehicle
from tests.flight_helpers import kinds, run_for, wait_until


def test_identity_time_and_home_offset():
    a = Vehicle(load_config(), instance=0)
    b = Vehicle(load_config(), instance=3, offset_ne=(0.0, 10.0))
    assert (a.sysid, b.sysid, b.instance) == (1, 4, 3)
    assert a.dt_us == 4000 and a.dt == 4e-3 and a.t_us == 0   # physics 250 Hz (issue 17)
    a.run_until(6_000)     # runs whole steps: to the first step at or after 6 ms
    assert a.t_us == 8_000 and a.state.t_us == 8_000
    # each vehicle's local frame starts at its own spawn point, homes 10 m apart (east)
    assert b.state.pos_ned == (0.0, 0.0, 0.0)
    n, e, d = a.home.lla_to_ned(b.home.lat_deg, b.home.lon_deg, b.home.alt_amsl)
    assert abs(n) < 1e-6 and abs(e - 10.0) < 1e-6 and abs(d) < 1e-9


def test_lambda_param_reaches_model_next_step_with_event():
    v = Vehicle(load_config())
    seen = []
    v.subscribe(seen.append)
    v.tick()
    assert v.params.set("SIM_MOT3_LAMBDA", 0.5) is None
    assert v.model.lam[2] == 1.0            # not before the next step
    v.tick()
    assert v.model.lam[2] == 0.5 and v.state.lam[2] == 0.5
    ev = [e for e in seen if e.kind == "fault"]
    assert len(ev) == 1 and ev[0].text == "motor 3 effectiveness 0.50" and ev[0].data["motor"] == 3
    assert v.params.set("SIM_MOT3_LAMBDA", 1.5) is not None   # out of range: refused
    v.params.set("SIM_MOT3_LAMBDA", 1.0)
    v.tick()
    assert kinds(v, "fault")[-1].text == "motor 3 effectiveness cleared"


def test_lambda_from_config_applied_at_start():
    v = Vehicle(load_config(overrides={"params": {"SIM_MOT2_LAMBDA": 0.8}}))
    v.tick()
    assert v.model.lam == [1.0, 0.8, 1.0, 1.0]


def test_loop_rates_configurable():
    cfg = load_config(overrides={"control": {"pos_rate_hz": 100, "att_rate_hz": 500},
                                 "physics": {"rate_hz": 2000}})
    v = Vehicle(cfg)
    assert v.dt_us == 500 and v._outer_div == 20 and v.controller.att_div == 4
    v.commander.arm()
    v.commander.takeoff(5.0)
    wait_until(v, lambda v: v.commander.mode.name == "HOLD", 15.0)
    run_for(v, 3.0)
    assert abs(v.state.pos_ned[2] + 5.0) < 0.05 and math.hypot(*v.state.pos_ned[:2]) < 0.05


def test_deterministic():
    def fly():
        v = Vehicle(load_config())
        v.commander.arm()
        v.commander.takeoff(3.0)
        run_for(v, 4.0)
        v.commander.goto(5.0, 2.0, -3.0, 1.0)
        run_for(v, 3.0)
        return v.state.pos_ned, v.state.q_frd_ned
    assert fly() == fly()


# CPython (3.11, 3.12) keeps an instance's attributes inline, read by the fast specialised
# LOAD_ATTR_INSTANCE_VALUE, only while it has fewer than 30; from 30 on they live in a
# dict and every attribute read and write on the tick is slower (the Controller at 31 cost
# about 0.45 % of a tick).
_INLINE_ATTRS_MAX = 29


def test_tick_objects_keep_their_attributes_inline():
    v = Vehicle(load_config())
    v.commander.arm()
    v.commander.takeoff(3.0)
    run_for(v, 4.0)     # attributes set on the way (take-off, hover) count too
    c = v.controller
    for obj in (v, v.state, v.model, c, c.rate, c.att, c.pos, c.alloc, v.commander,
                v.commander.sp, v.failsafe, v.battery):
        n = len(vars(obj)) if hasattr(obj, "__dict__") else 0
        assert n <= _INLINE_ATTRS_MAX, f"{type(obj).__name__} has {n} instance attributes"


def test_the_estimator_keeps_its_attributes_inline_too():
    v = Vehicle(load_config(overrides={"estimator": {"source": "ekf"}}))
    v.commander.arm()
    v.commander.takeoff(3.0)
    run_for(v, 4.0)
    est = v.nav.step.__self__
    for obj in (est, est.imu, v.nav):
        n = len(vars(obj)) if hasattr(obj, "__dict__") else 0
        assert n <= _INLINE_ATTRS_MAX, f"{type(obj).__name__} has {n} instance attributes"
