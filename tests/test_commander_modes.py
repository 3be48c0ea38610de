"""Commander: arming checks and refusals with reasons, auto-disarm, mode guards, RTL,
offboard (setpoint kinds, stream required, loss -> Hold), manual modes."""
import math

from sitl.api import LandedState, Mode, OffboardSetpoint
from tests.flight_helpers import hover_at, kinds, make_vehicle, run_for, wait_until


def test_arm_disarm_and_preflight_auto_disarm():
    v = make_vehicle()
    c = v.commander
    run_for(v, 0.2)
    assert c.arm().ok and c.armed and kinds(v, "arm")
    assert c.landed_state == LandedState.ON_GROUND
    run_for(v, 1.0)
    assert all(0.0 < f < 0.5 for f in v.state.f_cmd)           # spinning at idle
    t = wait_until(v, lambda v: not c.armed, 12.0)
    assert abs(t + 1.0 - v.params["COM_DISARM_PRFLT"]) < 0.1
    assert "takeoff" in kinds(v, "disarm")[-1].text.lower()


def test_arming_refusals_carry_reasons():
    v = make_vehicle()
    c = v.commander
    run_for(v, 0.2)
    for mode in (Mode.LAND,):
        assert c.set_mode(mode).ok
        r = c.arm()
        assert not r.ok and "not armable" in r.reason and not c.armed
    assert kinds(v, "refused")[-1].text == r.reason
    r = c.set_mode(Mode.POSCTL)
    assert not r.ok and "manual control" in r.reason and r.temporary
    r = c.set_mode(Mode.OFFBOARD)
    assert not r.ok and "offboard" in r.reason
    assert c.set_mode(Mode.RTL).ok                    # PX4: selectable, but not armable
    r = c.arm()
    assert not r.ok and "Return mode is not armable" in r.reason
    assert c.set_mode(Mode.HOLD).ok and c.arm().ok
    assert c.arm().ok          # already armed: accepted, no change


def test_disarm_in_air_denied_unless_forced_and_kill():
    v = hover_at(5.0, settle=1.0)
    c = v.commander
    r = c.disarm()
    assert not r.ok and "not landed" in r.reason and c.armed
    assert c.kill().ok and not c.armed
    run_for(v, 0.5)
    assert v.state.f_cmd == (0.0, 0.0, 0.0, 0.0) and v.state.v_ned[2] > 3.0   # falling


def test_takeoff_accepted_while_disarmed_then_arm_qgc_style():
    v = make_vehicle({"MIS_TAKEOFF_ALT": 4.0})
    c = v.commander
    run_for(v, 0.2)
    assert c.takeoff().ok and c.mode == Mode.TAKEOFF and not c.armed
    run_for(v, 1.0)
    assert v.model.on_ground
    assert c.arm().ok
    wait_until(v, lambda v: c.mode == Mode.HOLD, 10.0)
    run_for(v, 2.0)
    assert abs(-v.state.pos_ned[2] - 4.0) < 0.2


def test_rtl_climbs_returns_and_lands():
    v = hover_at(5.0, params={"RTL_RETURN_ALT": 12.0, "RTL_DESCEND_ALT": 8.0}, settle=1.0)
    c = v.commander
    assert c.goto(15.0, 10.0, -5.0).ok
    run_for(v, 8.0)
    assert c.rtl().ok and c.mode == Mode.RTL
    hmax = []
    wait_until(v, lambda v: (hmax.append(-v.state.pos_ned[2]) or not c.armed), 90.0)
    n, e, _ = v.state.pos_ned
    assert 11.0 < max(hmax) < 13.0
    assert math.hypot(n, e) < 1.0 and v.model.on_ground
    assert c.mode == Mode.HOLD        # PX4: back to the last armable mode chosen, Hold


def _stream(v, sp_fn, seconds):
    end = v.t_us + int(seconds * 1e6)
    while v.t_us < end:
        v.commander.offboard_setpoint(sp_fn(v.t_us))
        run_for(v, 0.05)


def test_offboard_position_velocity_attitude_and_loss():
    v = hover_at(5.0, settle=1.0)
    c = v.commander
    pos = lambda t: OffboardSetpoint(t_us=t, position_ned=(3.0, -2.0, -6.0), yaw=0.5)  # noqa
    _stream(v, pos, 0.3)
    assert c.set_mode(Mode.OFFBOARD).ok
    _stream(v, pos, 8.0)
    n, e, d = v.state.pos_ned
    assert math.dist((n, e, d), (3.0, -2.0, -6.0)) < 0.1
    assert abs(v.state.euler[2] - 0.5) < 0.05
    vel = lambda t: OffboardSetpoint(t_us=t, velocity_ned=(1.0, 0.0, 0.0), yaw=0.5)  # noqa
    _stream(v, vel, 4.0)
    assert abs(v.state.v_ned[0] - 1.0) < 0.1 and abs(v.state.v_ned[2]) < 0.1
    hover = v.model.m * v.model.g / (4 * v.model.f_max)
    att = lambda t: OffboardSetpoint(t_us=t, q_frd_ned=(math.cos(0.05), 0.1 * 0 + math.sin(0.05), 0.0, 0.0),  # noqa
                                     thrust=hover / math.cos(0.1))
    _stream(v, att, 1.0)
    assert abs(v.state.euler[0] - 0.1) < 0.02
    # stream stops -> failsafe to Hold after COM_OF_LOSS_T
    t = wait_until(v, lambda v: c.mode == Mode.HOLD, 5.0)
    assert t <= v.params["COM_OF_LOSS_T"] + 0.2
    assert kinds(v, "failsafe")


def test_posctl_holds_with_centred_sticks_and_flies_with_stick():
    v = hover_at(5.0, {"NAV_RCL_ACT": 1}, settle=1.0)   # manual-control loss -> Hold
    c = v.commander

    def sticks(roll, pitch, yaw, thr, seconds):
        end = v.t_us + int(seconds * 1e6)
        while v.t_us < end:
            c.manual_control(roll, pitch, yaw, thr)
            run_for(v, 0.05)
    sticks(0.0, 0.0, 0.0, 0.0, 0.2)
    assert c.set_mode(Mode.POSCTL).ok
    p0 = v.state.pos_ned
    sticks(0.0, 0.0, 0.0, 0.0, 3.0)
    assert math.dist(v.state.pos_ned, p0) < 0.1
    sticks(0.0, 1.0, 0.0, 0.0, 3.0)                 # full forward: north at heading 0
    assert v.state.v_ned[0] > 5.0
    sticks(0.0, 0.0, 0.0, 0.0, 6.0)
    n1 = v.state.pos_ned[0]
    sticks(0.0, 0.0, 0.0, 0.0, 2.0)
    assert abs(v.state.pos_ned[0] - n1) < 0.1 and abs(v.state.v_ned[0]) < 0.1
    sticks(0.0, 0.0, 0.0, 1.0, 2.0)                  # climb
    assert v.state.v_ned[2] < -2.0
    # sticks lost -> NAV_RCL_ACT (1: Hold)
    wait_until(v, lambda v: c.mode == Mode.HOLD, 2.0)


def test_stabilized_attitude_from_sticks():
    v = hover_at(5.0, settle=1.0)
    c = v.commander
    c.manual_control(0.0, 0.0, 0.0, 0.0)
    assert c.set_mode(Mode.STABILIZED).ok
    for _ in range(20):
        c.manual_control(0.5, 0.0, 0.0, 0.0)
        run_for(v, 0.05)
    want = 0.5 * math.radians(v.params["MPC_MAN_TILT_MAX"])
    assert abs(v.state.euler[0] - want) < 0.03


def test_rtl_return_altitude_cone_near_home():
    from sitl.control.tasks import RtlTask
    v = hover_at(3.0, settle=0.5)
    c = v.commander
    t = RtlTask()
    assert t.return_height(c.task_context(), v.state) == -v.state.pos_ned[2]   # over home: stays at its height
    c.goto(6.0, 0.0, -3.0)
    run_for(v, 6.0)
    assert abs(t.return_height(c.task_context(), v.state) - 6.0) < 0.2   # 45 deg cone at 6 m distance
    c.goto(30.0, 0.0, -3.0)
    run_for(v, 10.0)
    assert t.return_height(c.task_context(), v.state) == v.params["RTL_RETURN_ALT"]
