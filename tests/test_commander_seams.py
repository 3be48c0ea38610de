"""The commander / flight task / mission seams, driven by hand (no vehicle, no physics):
tasks are functions of a read-only TaskContext that return their own setpoint and events;
MissionProgress is the one owner of mission progress; the mode table holds callables; the
commander takes the failsafe monitor's view as a constructor argument.

GIVEN / WHEN / THEN, in the manner of PX4's PositionControlTest.cpp."""
import math
from dataclasses import replace

import pytest

from sitl.mission import store as ms
from sitl import paramdefs
from sitl.commander import modes
from sitl.api import MissionItem, Mode, OffboardSetpoint, VehicleState
from sitl.commander import Commander
from sitl.control import setpoint as spk
from sitl.control.flight_task import Limits, TaskContext, TaskEvent
from sitl.control.setpoint import Setpoint
from sitl.control.tasks import GotoTask, LandTask, ManualTask, OffboardTask, RtlTask
from sitl.control.trajectory import Shaper
from sitl.commander.landing import GroundState
from sitl.mission.executor import MissionProgress, MissionTask
from sitl.model.frames import Home
from sitl.params import ParamStore

M, G, F_MAX, DT = 1.5, 9.81, 8.0, 0.02
HOME = Home(47.397742, 8.545594, 488.0)


def make_ctx(pos=(0.0, 0.0, -5.0), landed=False, items=(), params=None):
    p = ParamStore(paramdefs.ALL)
    for k, v in (params or {}).items():
        p.set(k, v)
    ctx = TaskContext(Limits(p, M, G, F_MAX), p, HOME, DT, Setpoint())
    ctx.st = VehicleState(pos_ned=pos, on_ground=landed)
    ctx.landed = landed
    ctx.offboard = OffboardSetpoint(t_us=-1)
    ctx.mission_items = list(items)
    return ctx


def at_rest(pos, yaw=0.0):
    s = Shaper()
    s.reset(*pos, yaw=yaw)
    return s


def snapshot(ctx):
    """Everything a task could write in its context (the context's own slots, the sticks,
    the limits, the setpoint it was given)."""
    own = tuple((k, getattr(ctx, k)) for k in TaskContext.__slots__)
    return (own, vars(ctx.sticks).copy(), vars(ctx.lim).copy(),
            tuple(getattr(ctx.sp, k) for k in Setpoint.__slots__))


def fly(task, ctx, steps, follow=True):
    """Update the task `steps` times; the vehicle sits on the setpoint (follow) or stays
    put. Returns all events in order."""
    out = []
    for _ in range(steps):
        out += task.update(ctx)
        if follow:
            s = task.traj
            ctx.st = replace(ctx.st, pos_ned=(s.x, s.y, s.z))
    return out


def kinds(events):
    return [e.kind for e in events]


# --- tasks: context in, own setpoint and events out ---------------------------------------
def test_goto_task_flies_its_own_setpoint_and_leaves_the_context_alone():
    # GIVEN a vehicle hovering at 5 m and a Goto task 10 m north, heading kept
    ctx = make_ctx()
    task = GotoTask(10.0, 0.0, -5.0)
    prev = at_rest((0.0, 0.0, -5.0), yaw=0.3)
    before = snapshot(ctx)
    # WHEN it is activated from the previous trajectory and updated for 1 s
    assert task.activate(ctx, prev) == ()
    events = fly(task, ctx, 50, follow=False)
    # THEN its own setpoint moves north at no more than the cruise speed, keeping the
    # heading it took over; no events; neither the context nor prev changed
    sp = task.sp
    assert sp.kind == spk.TRAJECTORY and 0.0 < sp.x < 10.0 and sp.y == 0.0 and sp.z == -5.0
    assert 0.0 < sp.vx <= ctx.speed and sp.yaw == pytest.approx(0.3) and not sp.landing
    assert events == []
    assert snapshot(ctx) == before
    assert (prev.x, prev.yaw) == (0.0, 0.3)


def test_goto_speed_comes_from_the_context_override_and_is_clamped():
    # GIVEN a context with a DO_CHANGE_SPEED override of 2 m/s, then of 50 m/s
    for override, want in ((2.0, 2.0), (50.0, None)):
        ctx = make_ctx()
        ctx.speed_override = override
        want = want if want is not None else ctx.lim.xy_vel_max
        task = GotoTask(1000.0, 0.0, -5.0)
        task.activate(ctx, at_rest((0.0, 0.0, -5.0)))
        # WHEN it flies for 10 s
        fly(task, ctx, 500, follow=False)
        # THEN it cruises at the override, never above MPC_XY_VEL_MAX
        assert task.sp.vx == pytest.approx(want)


def test_takeoff_goto_reports_done_once_at_height():
    # GIVEN a takeoff task to 3 m from the ground, the vehicle following its setpoint
    ctx = make_ctx(pos=(0.0, 0.0, 0.0))
    task = GotoTask(0.0, 0.0, -3.0, 0.0, v_z=ctx.lim.tko_speed, done_when_reached=True)
    task.activate(ctx, at_rest((0.0, 0.0, 0.0)))
    assert task.taking_off
    # WHEN it climbs for 20 s
    events = fly(task, ctx, 1000)
    # THEN it said "done, hold here" (with its target), and nothing else
    assert kinds(events)[0] == "done" and set(kinds(events)) == {"done"}
    assert events[0].target == (0.0, 0.0, -3.0, 0.0)


def test_takeoff_goto_is_never_done_while_landed():
    # GIVEN the same takeoff, but the land detector still says landed
    ctx = make_ctx(pos=(0.0, 0.0, 0.0), landed=True)
    task = GotoTask(0.0, 0.0, -3.0, 0.0, v_z=1.0, done_when_reached=True)
    task.activate(ctx, at_rest((0.0, 0.0, 0.0)))
    # WHEN it climbs
    # THEN no "done"
    assert fly(task, ctx, 1000) == []


def test_land_task_descends_velocity_controlled_and_flags_landing():
    # GIVEN a Land task at 10 m, above MPC_LAND_ALT1
    ctx = make_ctx(pos=(2.0, 1.0, -10.0))
    task = LandTask()
    task.activate(ctx, at_rest((2.0, 1.0, -10.0), yaw=1.0))
    # WHEN it runs for 3 s with the vehicle not moving
    events = fly(task, ctx, 150, follow=False)
    # THEN: no position on z, descending at MPC_Z_V_AUTO_DN, over where it was, yaw kept
    sp = task.sp
    assert math.isnan(sp.z) and sp.vz == pytest.approx(ctx.lim.v_dn)
    assert (sp.x, sp.y) == (2.0, 1.0) and sp.yaw == 1.0 and sp.landing and events == []


def test_manual_pos_task_reads_sticks_from_the_context():
    # GIVEN POSCTL at 5 m with full forward stick
    ctx = make_ctx()
    ctx.sticks.set(0.0, 1.0, 0.0, 0.0, 0)
    task = ManualTask("pos")
    task.activate(ctx, at_rest((0.0, 0.0, -5.0)))
    # WHEN it runs for 2 s
    fly(task, ctx, 100)
    # THEN it flies north at MPC_VEL_MANUAL and holds the height
    assert task.sp.vx == pytest.approx(ctx.lim.vel_manual) and task.sp.z == -5.0


def test_offboard_task_passes_the_context_setpoint_through():
    # GIVEN an offboard velocity setpoint in the context
    ctx = make_ctx()
    ctx.offboard = OffboardSetpoint(t_us=0, velocity_ned=(1.0, -2.0, 0.5), yaw=0.7)
    task = OffboardTask()
    task.activate(ctx, at_rest((0.0, 0.0, -5.0)))
    # WHEN it is updated once
    # THEN the setpoint is the offboard one, unshaped, and the next task must not continue
    # its trajectory
    assert task.update(ctx) == ()
    sp = task.sp
    assert (sp.vx, sp.vy, sp.vz) == (1.0, -2.0, 0.5) and math.isnan(sp.x)
    assert sp.yaw == pytest.approx(0.7)
    assert not task.keeps_trajectory


def test_rtl_legs_continue_each_others_trajectory():
    # GIVEN RTL from 20 m north at 5 m (RTL_RETURN_ALT 8 m, no wait at RTL_DESCEND_ALT)
    ctx = make_ctx(pos=(20.0, 0.0, -5.0), params={"RTL_RETURN_ALT": 8.0,
                                                    "RTL_DESCEND_ALT": 4.0, "RTL_LAND_DELAY": 0.0})
    task = RtlTask()
    task.activate(ctx, at_rest((20.0, 0.0, -5.0)))
    assert task.phase == "climb" and task.h_return == 8.0
    phases = []
    # WHEN the vehicle follows its setpoint
    for _ in range(3000):
        assert task.update(ctx) == ()
        s = task.traj
        ctx.st = replace(ctx.st, pos_ned=(s.x, s.y, s.z if not math.isnan(task.sp.z) else
                                          ctx.st.pos_ned[2] + task.sp.vz * DT))
        if not phases or phases[-1] != task.phase:
            phases.append(task.phase)
    # THEN it went climb -> return -> descend -> land, ending over home
    assert phases == ["climb", "return", "descend", "land"]
    assert math.hypot(*ctx.st.pos_ned[:2]) < 0.01 and task.sp.landing


# --- the mission: its task reports, MissionProgress owns ----------------------------------
def wp(seq, n, e, alt, hold=0.0):
    lat, lon, _ = HOME.ned_to_lla(n, e, 0.0)
    return MissionItem(seq=seq, frame=6, command=ms.NAV_WAYPOINT, param1=hold,
                       param4=math.nan, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=alt)


def test_mission_executor_advances_through_items_by_events():
    # GIVEN a stored mission: waypoint, DO_CHANGE_SPEED 3 m/s, waypoint; in the air
    items = [wp(0, 10.0, 0.0, 5.0),
             MissionItem(seq=1, frame=6, command=ms.DO_CHANGE_SPEED, param2=3.0),
             wp(2, 10.0, 10.0, 5.0)]
    ctx = make_ctx(items=items)
    progress = MissionProgress()
    progress.loaded(len(items))
    ctx.mission_seq = progress.resume_seq
    task = MissionTask()
    events = list(task.activate(ctx, at_rest((0.0, 0.0, -5.0))))
    # WHEN the vehicle follows the setpoint until the task has nothing more to say
    events += fly(task, ctx, 3000)
    notes = [progress.apply(e, len(items)) for e in events]
    # THEN the events came in mission order, the task never touched the progress, and
    # the progress, fed the events, is complete at the last item with the new speed
    assert kinds(events) == ["mission_started", "item_reached", "speed", "item_done",
                             "item_reached", "mission_complete"]
    assert [e.seq for e in events if e.kind in ("item_reached", "item_done")] == [0, 1, 2]
    assert progress.state == ms.COMPLETE and progress.current == 2
    assert progress.speed_override == 3.0
    assert [n[1] for n in notes if n] == ["Mission item 0 reached", "Mission item 1 done",
                                          "Mission item 2 reached", "Mission finished, loitering"]
    assert task.kind == "done"                 # loiters at the last waypoint
    assert (task.leg.tx, task.leg.ty) == pytest.approx((10.0, 10.0), abs=0.05)


def test_mission_speed_change_applies_on_the_step_it_is_read():
    # GIVEN a mission whose first item is DO_CHANGE_SPEED 2 m/s, then a far waypoint
    items = [MissionItem(seq=0, frame=6, command=ms.DO_CHANGE_SPEED, param2=2.0),
             wp(1, 100.0, 0.0, 5.0)]
    ctx = make_ctx(items=items)
    task = MissionTask()
    # WHEN it starts (in the air) and flies 10 s with the context's override still unset
    events = task.activate(ctx, at_rest((0.0, 0.0, -5.0)))
    assert events[1] == TaskEvent("speed", value=2.0)
    ctx.speed_override = 2.0      # what the commander does with the event
    fly(task, ctx, 500, follow=False)
    # THEN it cruises at 2 m/s
    assert task.sp.vx == pytest.approx(2.0)


def test_mission_started_on_the_ground_climbs_first():
    # GIVEN a landed vehicle and a mission at 12 m
    ctx = make_ctx(pos=(0.0, 0.0, 0.0), landed=True, items=[wp(0, 10.0, 0.0, 12.0)])
    task = MissionTask()
    # WHEN it is activated
    assert kinds(task.activate(ctx, at_rest((0.0, 0.0, 0.0)))) == ["mission_started"]
    # THEN it climbs vertically to the first item's height (more than MIS_TAKEOFF_ALT)
    assert task.kind == "climb" and task.taking_off
    assert (task.leg.tx, task.leg.ty, task.leg.tz) == (0.0, 0.0, -12.0)


def test_mission_progress_rules():
    # GIVEN a loaded mission of 3 items
    p = MissionProgress()
    p.loaded(3)
    assert (p.current, p.state, p.resume_seq) == (0, ms.NOT_STARTED, 0)
    # WHEN paused before it started THEN nothing changes
    p.pause()
    assert p.state == ms.NOT_STARTED
    # WHEN started at 1 and paused THEN PAUSED, resuming at 1
    p.apply(TaskEvent("mission_started", seq=1), 3)
    p.pause()
    assert (p.state, p.resume_seq) == (ms.PAUSED, 1)
    # WHEN complete THEN current stays a valid item and a restart begins at 0
    p.apply(TaskEvent("mission_complete"), 3)
    assert (p.state, p.current, p.resume_seq) == (ms.COMPLETE, 2, 0)
    # WHEN jumped to 1 without restarting THEN not started again, at 1
    p.jump(1, restarting=False)
    assert (p.state, p.current, p.resume_seq) == (ms.NOT_STARTED, 1, 1)
    # WHEN cleared THEN no mission
    p.loaded(0)
    assert p.state == ms.NO_MISSION


def test_item_rules_live_in_the_store_and_name_the_field():
    # GIVEN items with an infinite param3, an unsupported frame, a NaN altitude
    bad = [(MissionItem(seq=0, frame=6, command=16, param3=math.inf, x=1, y=1), "param3"),
           (MissionItem(seq=0, frame=1, command=16, x=1, y=1), "frame"),
           (MissionItem(seq=0, frame=6, command=16, x=1, y=1, z=math.nan), "z"),
           (MissionItem(seq=0, frame=6, command=16, x=0, y=0), "x"),
           (MissionItem(seq=0, frame=6, command=82, x=1, y=1), "command")]
    for item, field in bad:
        # WHEN checked THEN refused, naming the field; the store keeps its old mission
        why = ms.check_item(item)
        assert why is not None and why.field == field, (why, field)
        store = ms.MissionStore()
        assert store.replace([item]) == why and store.items == []
    assert ms.check_count(ms.MAX_ITEMS) is None and ms.check_count(ms.MAX_ITEMS + 1)


# --- the commander: the table, the failsafe view ------------------------------------------
def test_mode_table_holds_callables():
    # GIVEN the mode table THEN every entry is a row of functions (no names to look up)
    assert set(Commander.TABLE) == set(modes.MODE_NAMES)
    for mode, spec in Commander.TABLE.items():
        for f in (spec.enter_guard, spec.arm_guard, spec.make_task, spec.on_ground):
            assert callable(f) and not isinstance(f, str), mode


class View:
    """A failsafe monitor's view, by hand."""
    def __init__(self, lost=True, alive=False):
        self.lost, self.setpoint_wall_alive, self.asked = lost, alive, []

    def manual_lost(self, t_us, last_sticks_us):
        self.asked.append((t_us, last_sticks_us))
        return self.lost


def make_commander(view):
    p = ParamStore(paramdefs.ALL)
    c = Commander(p, HOME, M, G, F_MAX, DT, lambda *a, **k: None, view)
    c.update(VehicleState(), 1_000, 0.0)
    return c


def test_commander_asks_the_failsafe_view_for_stick_and_stream_freshness():
    # GIVEN a commander whose failsafe view says the sticks are lost and no stream lives
    view = View(lost=True)
    c = make_commander(view)
    c.manual_control(0.0, 0.0, 0.0, 0.0)
    # WHEN a stick mode or OFFBOARD is asked for THEN refused with the view's verdict
    assert "manual control" in c.set_mode(Mode.POSCTL).reason
    assert view.asked[-1] == (1_000, 1_000)
    c.offboard_setpoint(OffboardSetpoint(t_us=-10_000_000))
    assert "offboard" in c.set_mode(Mode.OFFBOARD).reason
    # WHEN the view says they are alive THEN accepted
    view.lost, view.setpoint_wall_alive = False, True
    assert c.set_mode(Mode.POSCTL).ok and c.set_mode(Mode.OFFBOARD).ok


def test_commander_publishes_the_active_tasks_setpoint():
    # GIVEN an armed commander in Hold, hovering at 5 m
    c = make_commander(View(lost=False))
    st = VehicleState(pos_ned=(0.0, 0.0, -5.0), on_ground=False)
    sp = c.sp
    c.update(st, 2_000, M * G)
    assert c.arm(force=True).ok and c.mode == Mode.HOLD
    # WHEN it steps
    c.update(st, 3_000, M * G)
    # THEN the controller's setpoint (same record) is a copy of the task's, in the air
    assert c.sp is sp and sp.kind == spk.TRAJECTORY and sp.in_air
    assert (sp.x, sp.y, sp.z) == (c.task.sp.x, c.task.sp.y, c.task.sp.z) == (0.0, 0.0, -5.0)
    assert isinstance(c.task, GotoTask)


def test_ground_state_auto_disarm_reasons():
    # GIVEN a ground state armed at t = 0 on the ground
    p = ParamStore(paramdefs.ALL)
    g = GroundState(p, M * G)
    g.armed(0, True)
    # WHEN no takeoff follows within COM_DISARM_PRFLT THEN the preflight reason
    assert g.disarm_reason(int(p["COM_DISARM_PRFLT"] * 1e6) - 1) is None
    assert "COM_DISARM_PRFLT" in g.disarm_reason(int(p["COM_DISARM_PRFLT"] * 1e6))
    # WHEN it lifts off THEN "takeoff", and no disarm in the air
    assert g.step(VehicleState(pos_ned=(0, 0, -1.0), on_ground=False), 0.0, False, DT) == "takeoff"
    assert not g.landed and g.disarm_reason(10**9) is None
