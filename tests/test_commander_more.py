"""Commander: mission pause/resume and NAV_LAND, offboard takeoff from the ground,
ALTCTL, reposition refusals, DO_CHANGE_SPEED on a reposition."""
import math

from sitl.mission import store as ms
from sitl.api import MissionItem, Mode, OffboardSetpoint
from tests.flight_helpers import hover_at, kinds, make_vehicle, run_for, wait_until
from tests.test_flight_mission import wp


def test_mission_pause_resume_and_nav_land():
    v = hover_at(8.0, settle=1.0)
    c = v.commander
    items = [wp(v, 0, 30.0, 0.0, 8.0), MissionItem(seq=1, frame=6, command=21, x=0, y=0, z=0.0)]
    assert c.mission_set(items).ok and c.mission_start().ok
    run_for(v, 3.0)
    assert c.mission_state == ms.ACTIVE
    assert c.hold().ok and c.mission_state == ms.PAUSED
    run_for(v, 3.0)
    n_paused = v.state.pos_ned[0]
    run_for(v, 1.0)
    assert abs(v.state.pos_ned[0] - n_paused) < 0.2 and abs(v.state.v_ned[0]) < 0.3
    assert c.set_mode(Mode.MISSION).ok and c.mission_state == ms.ACTIVE and c.mission_current == 0
    wait_until(v, lambda v: c.mission_current == 1, 20.0)
    wait_until(v, lambda v: c.mission_state == ms.COMPLETE, 30.0)
    # NAV_LAND without a position lands where it starts (PX4): within NAV_ACC_RAD of wp 0
    assert v.model.on_ground and abs(v.state.pos_ned[0] - 30.0) < v.params["NAV_ACC_RAD"] + 0.3
    wait_until(v, lambda v: not c.armed, 4.0)
    assert [e.data["seq"] for e in kinds(v, "mission_item_reached")] == [0, 1]


def test_mission_set_current_jumps():
    v = hover_at(5.0, settle=0.5)
    c = v.commander
    items = [wp(v, 0, 10.0, 0.0, 5.0), wp(v, 1, 0.0, 10.0, 5.0)]
    c.mission_set(items)
    assert not c.mission_set_current(5).ok
    assert c.mission_set_current(1).ok
    c.mission_start()
    wait_until(v, lambda v: c.mission_state == ms.COMPLETE, 20.0)
    assert [e.data["seq"] for e in kinds(v, "mission_item_reached")] == [1]


def test_offboard_takes_off_from_ground():
    v = make_vehicle()
    c = v.commander
    run_for(v, 0.2)
    sp = lambda t: OffboardSetpoint(t_us=t, position_ned=(0.0, 0.0, -3.0))  # noqa: E731
    for _ in range(5):
        c.offboard_setpoint(sp(v.t_us))
        run_for(v, 0.05)
    assert c.set_mode(Mode.OFFBOARD).ok and c.arm().ok
    for _ in range(120):
        c.offboard_setpoint(sp(v.t_us))
        run_for(v, 0.05)
    assert abs(v.state.pos_ned[2] + 3.0) < 0.1 and not c.landed


def test_altctl_holds_altitude_and_tilts_with_stick():
    v = hover_at(5.0, settle=1.0)
    c = v.commander

    def sticks(roll, pitch, thr, seconds):
        end = v.t_us + int(seconds * 1e6)
        while v.t_us < end:
            c.manual_control(roll, pitch, 0.0, thr)
            run_for(v, 0.05)
    sticks(0, 0, 0, 0.1)
    assert c.set_mode(Mode.ALTCTL).ok
    sticks(0.0, 0.5, 0.0, 2.0)
    assert v.state.v_ned[0] > 2.0                     # drifts forward with the stick tilt
    assert abs(v.state.pos_ned[2] + 5.0) < 0.2        # altitude held
    sticks(0.0, 0.0, -1.0, 1.5)
    assert v.state.v_ned[2] > 1.0                      # throttle down: descend


def test_reposition_refusals_and_speed():
    v = make_vehicle()
    c = v.commander
    run_for(v, 0.2)
    r = c.goto(10.0, 0.0, -5.0)
    assert not r.ok and r.temporary and "not in the air" in r.reason
    assert not c.set_speed(-3.0).ok
    v = hover_at(5.0, settle=0.5)
    c = v.commander
    assert not c.goto(math.nan, 0.0, -5.0).ok
    assert c.set_speed(2.0).ok
    assert c.goto(20.0, 0.0, -5.0).ok
    top = []
    run_for(v, 6.0, lambda v: top.append(v.state.v_ned[0]))
    assert 1.8 < max(top) < 2.3
    # Faster than MPC_XY_VEL_MAX: accepted, flown at the limit (PX4 clamps it too).
    v.params.set("MPC_XY_VEL_MAX", 4.0)
    assert c.set_speed(50.0).ok
    assert c.goto(-20.0, 0.0, -5.0).ok
    low = []
    run_for(v, 9.0, lambda v: low.append(v.state.v_ned[0]))
    assert 3.6 < -min(low) < 4.4


def _stream(v, fn, seconds):
    end = v.t_us + int(seconds * 1e6)
    while v.t_us < end:
        v.commander.offboard_setpoint(fn(v.t_us))
        run_for(v, 0.02)


def test_offboard_acceleration_and_body_rates():
    v = hover_at(10.0, settle=1.0)
    c = v.commander
    acc = lambda t: OffboardSetpoint(t_us=t, accel_ned=(1.0, 0.0, 0.0), yaw=0.0)  # noqa: E731
    _stream(v, acc, 0.2)
    assert c.set_mode(Mode.OFFBOARD).ok
    v0 = v.state.v_ned[0]
    _stream(v, acc, 2.0)
    a = (v.state.v_ned[0] - v0) / 2.0
    assert 0.7 < a < 1.1                               # ~1 m/s^2 north (minus drag)
    assert abs(v.state.v_ned[2]) < 0.3
    hover = v.model.m * v.model.g / (4 * v.model.f_max)
    rates = lambda t: OffboardSetpoint(t_us=t, body_rates_frd=(0.0, 0.0, 0.5), thrust=hover)  # noqa: E731
    _stream(v, rates, 1.5)
    assert abs(v.state.omega_frd[2] - 0.5) < 0.05
    assert abs(v.state.omega_frd[0]) < 0.05 and abs(v.state.omega_frd[1]) < 0.05


def test_stabilized_landing_auto_disarms():
    v = hover_at(2.0, settle=1.0)
    c = v.commander
    c.manual_control(0.0, 0.0, 0.0, 0.0)
    assert c.set_mode(Mode.STABILIZED).ok
    # throttle a little below hover: a gentle descent, then idle on the ground
    end = v.t_us + 20_000_000
    while c.armed and v.t_us < end:
        c.manual_control(0.0, 0.0, 0.0, -0.05 if not v.model.on_ground else -1.0)
        run_for(v, 0.05)
    assert not c.armed and v.model.on_ground and kinds(v, "landed")
    assert v.model.touchdown_speed < 1.5


def test_home_moves_to_where_the_vehicle_is_armed():
    """As PX4: home is set at arming (on the ground); RTL and the geofence use it, the local
    frame's origin stays at the spawn point."""
    v = hover_at(5.0, {"RTL_RETURN_ALT": 8.0, "COM_DISARM_LAND": 0.5}, settle=0.5)
    c = v.commander
    assert c.home_ned == (0.0, 0.0, 0.0)
    assert c.goto(25.0, -10.0, -5.0).ok
    wait_until(v, lambda v: math.hypot(v.state.pos_ned[0] - 25.0, v.state.pos_ned[1] + 10.0) < 0.3,
               20.0)
    assert c.land().ok
    wait_until(v, lambda v: not c.armed, 30.0)
    n0, e0, _ = v.state.pos_ned
    assert c.arm().ok
    assert c.home_ned[:2] == (n0, e0)
    assert [e.data["n"] for e in kinds(v, "home_set")][-1] == n0
    assert c.takeoff(5.0).ok
    wait_until(v, lambda v: c.mode == Mode.HOLD, 30.0)
    assert c.goto(0.0, 0.0, -5.0).ok                     # fly back over the spawn point
    wait_until(v, lambda v: math.hypot(*v.state.pos_ned[:2]) < 0.5, 30.0)
    assert c.set_mode(Mode.RTL).ok
    wait_until(v, lambda v: not c.armed, 80.0)
    assert math.hypot(v.state.pos_ned[0] - n0, v.state.pos_ned[1] - e0) < 0.5  # the new home


def test_offboard_entry_accepts_a_stream_live_in_wall_time():
    """At --speed 20 a 20 Hz (wall) MAVSDK stream is 1 Hz in sim time: entry accepts it when
    the failsafe monitor saw a setpoint within its wall-time grace, as loss detection does."""
    v = hover_at(3.0, settle=0.2)
    c = v.commander
    sp = OffboardSetpoint(t_us=v.t_us, position_ned=tuple(v.state.pos_ned))
    c.offboard_setpoint(sp)
    v.failsafe.offboard_setpoint(v.t_us, wall_s=100.0)
    run_for(v, 1.0)                                  # 1 s of sim time, 0.05 s of wall time
    v.failsafe.wall_now(100.05)
    assert c.set_mode(Mode.OFFBOARD).ok
    assert c.set_mode(Mode.HOLD).ok
    v.failsafe.wall_now(101.0)                       # the stream stopped (wall and sim)
    r = c.set_mode(Mode.OFFBOARD)
    assert not r.ok and "no offboard setpoint stream" in r.reason


def test_stick_loss_allows_for_wall_time():
    """At --speed 20 a joystick at 20 Hz (wall) is 1 Hz in sim time: POSCTL is entered and
    kept while sticks arrive within the wall-time grace, and left once they stop."""
    v = hover_at(3.0, settle=0.2)
    c = v.commander
    c.manual_control(0.0, 0.0, 0.0, 0.0)
    v.failsafe.manual_control(wall_s=100.0)
    run_for(v, 1.5)                                  # 1.5 s sim, 0.075 s wall
    v.failsafe.wall_now(100.075)
    assert c.set_mode(Mode.POSCTL).ok
    run_for(v, 1.5)
    assert c.mode == Mode.POSCTL                     # sim-stale, wall-fresh: kept
    v.failsafe.wall_now(102.0)                       # the joystick stopped
    run_for(v, 0.1)
    assert c.mode == Mode.RTL                        # NAV_RCL_ACT default 2, as PX4
    assert [e.text for e in kinds(v, "failsafe")] == ["Manual control lost: failsafe Return"]


def test_manual_control_loss_with_action_none_centres_the_sticks():
    """NAV_RCL_ACT 0: the mode stays, and stale sticks never keep steering."""
    v = hover_at(5.0, {"NAV_RCL_ACT": 0}, settle=0.2)
    c = v.commander
    for _ in range(10):
        c.manual_control(0.0, 0.0, 0.0, 0.0)
        run_for(v, 0.05)
    assert c.set_mode(Mode.POSCTL).ok
    for _ in range(10):
        c.manual_control(0.0, 1.0, 0.0, 0.0)        # full forward ...
        run_for(v, 0.05)
    run_for(v, 6.0)                                  # ... then the stream stops
    assert c.mode == Mode.POSCTL and kinds(v, "failsafe")
    assert (c.sticks.pitch, c.sticks.roll) == (0.0, 0.0)
    assert math.hypot(*v.state.v_ned[:2]) < 0.3       # stopped, not still flying forward
