"""Commander: land detection in every mode, as PX4's (issue 16, defect 7): an offboard
position setpoint on the ground lands and auto-disarms after COM_DISARM_LAND; one just
above the ground keeps hovering; POSCTL and Offboard descents report IN_AIR (PX4 reports
LANDING only for the auto landings), Land still reports LANDING."""
from sitl.api import LandedState, Mode, OffboardSetpoint
from tests.flight_helpers import hover_at, kinds, run_for, wait_until


def _offboard(v, d: float):
    """Stream an offboard position setpoint (0, 0, d) [m NED] at 20 Hz while ticking."""
    def step(v):
        if v.t_us % 50_000 < v.dt_us:
            v.commander.offboard_setpoint(OffboardSetpoint(v.t_us, position_ned=(0.0, 0.0, d)))
    return step


def _in_offboard(d: float):
    v = hover_at(3.0, settle=1.0)
    run_for(v, 0.3, _offboard(v, -3.0))
    assert v.commander.set_mode(Mode.OFFBOARD).ok
    run_for(v, 1.0, _offboard(v, -3.0))
    return v


def test_offboard_setpoint_on_the_ground_lands_and_disarms():
    v = _in_offboard(-3.0)
    c = v.commander
    states = set()
    feed = _offboard(v, 0.0)

    def each(v):
        feed(v)
        states.add(c.landed_state)
    t = wait_until(v, lambda v: (each(v), c.landed)[1], 20.0)
    assert t < 10.0 and v.model.on_ground and c.armed
    assert kinds(v, "landed"), "no 'Landing detected' event"
    assert LandedState.LANDING not in states         # PX4: IN_AIR until landed
    assert 0.0 < v.model.touchdown_speed < 1.0
    t_landed = v.t_us
    wait_until(v, lambda v: (feed(v), not c.armed)[1], v.params["COM_DISARM_LAND"] + 1.0)
    assert (v.t_us - t_landed) / 1e6 >= v.params["COM_DISARM_LAND"] - 0.05
    assert c.landed_state == LandedState.ON_GROUND and c.mode == Mode.OFFBOARD


def test_offboard_setpoint_just_above_the_ground_keeps_hovering():
    v = _in_offboard(-3.0)
    c = v.commander
    run_for(v, 15.0, _offboard(v, -0.1))
    assert abs(v.state.pos_ned[2] + 0.1) < 0.02 and not v.model.on_ground
    assert c.armed and not c.landed and c.landed_state == LandedState.IN_AIR
    assert not kinds(v, "landed")


def test_posctl_descent_reports_in_air_and_lands():
    v = hover_at(3.0, {"NAV_RCL_ACT": 1}, settle=1.0)
    c = v.commander

    def sticks(thr):
        def each(v):
            if v.t_us % 50_000 < v.dt_us:
                c.manual_control(0.0, 0.0, 0.0, thr)
        return each
    run_for(v, 0.2, sticks(0.0))
    assert c.set_mode(Mode.POSCTL).ok
    low = sticks(-1.0)
    states = set()
    wait_until(v, lambda v: (low(v), states.add(c.landed_state), c.landed)[2], 20.0)
    assert LandedState.LANDING not in states and LandedState.IN_AIR in states
    wait_until(v, lambda v: (low(v), not c.armed)[1], v.params["COM_DISARM_LAND"] + 1.0)


def test_land_mode_still_reports_landing():
    v = hover_at(3.0, settle=1.0)
    assert v.commander.land().ok
    wait_until(v, lambda v: v.commander.landed_state == LandedState.LANDING, 1.0)
    wait_until(v, lambda v: not v.commander.armed, 20.0)
