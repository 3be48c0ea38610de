"""failsafe.apply on the real Vehicle and Commander (in process, no sockets): each action
does what it says, a Hold stops a reposition, a crash decision kills the motors."""
from sitl.api import Mode, Result, Severity
from sitl.config import load_config
from sitl.failsafe import Action, Failsafe, apply
from sitl.vehicle import Vehicle


def airborne(alt=5.0):
    v = Vehicle(load_config(), instance=30)
    c = v.commander
    assert c.arm().ok
    assert c.takeoff(alt).ok
    v.run_until(v.t_us + 15_000_000)
    assert c.mode == Mode.HOLD and -v.state.pos_ned[2] > alt - 0.5
    return v


def fs(action):
    return Failsafe("test", action, Severity.CRITICAL, "test")


def test_rtl_land_and_none():
    v = airborne()
    c = v.commander
    assert apply(fs(Action.NONE), c).ok and c.mode == Mode.HOLD
    assert apply(fs(Action.RTL), c).ok and c.mode == Mode.RTL
    assert apply(fs(Action.RTL), c).ok and c.mode == Mode.RTL  # again: no-op
    assert apply(fs(Action.LAND), c).ok and c.mode == Mode.LAND
    assert apply(fs(Action.RTL), c).ok and c.mode == Mode.LAND  # landing already: keep


def test_hold_stops_a_reposition():
    v = airborne()
    c = v.commander
    assert c.goto(100.0, 0.0, -5.0).ok and c.mode == Mode.HOLD
    v.run_until(v.t_us + 4_000_000)
    n0 = v.state.pos_ned[0]
    assert n0 > 3.0  # on its way
    assert apply(fs(Action.HOLD), c).ok
    v.run_until(v.t_us + 15_000_000)
    assert abs(v.state.pos_ned[0] - n0) < 8.0  # braked near where the failsafe fired
    assert c.mode == Mode.HOLD


def test_disarm_kills_in_the_air_and_is_idempotent():
    v = airborne()
    c = v.commander
    assert apply(fs(Action.DISARM), c).ok
    assert not c.armed
    assert apply(fs(Action.TERMINATE), c).ok and not c.armed
    v.run_until(v.t_us + 3_000_000)
    assert v.state.on_ground  # it fell


class Controls:
    """A commander by hand: only what failsafe.apply may use (sitl.failsafe.Controls)."""
    def __init__(self, mode, state=None, refuse=()):
        self.armed, self.mode, self.state, self.refuse, self.calls = True, mode, state, refuse, []

    def _do(self, name, *args):
        self.calls.append((name,) + args)
        return Result.refuse("no") if name in self.refuse else Result.accept()

    def kill(self):
        self.armed = False
        return self._do("kill")

    def hold(self):
        return self._do("hold")

    def rtl(self):
        return self._do("rtl")

    def land(self):
        return self._do("land")

    def goto(self, n, e, d, yaw=None):
        return self._do("goto", n, e, d)


def test_apply_uses_only_the_controls_and_falls_back():
    from sitl.api import VehicleState
    # GIVEN Hold with a state: a Hold failsafe stops where the vehicle is
    c = Controls(Mode.HOLD, VehicleState(pos_ned=(1.0, 2.0, -3.0)))
    assert apply(fs(Action.HOLD), c).ok and c.calls == [("goto", 1.0, 2.0, -3.0)]
    # GIVEN Hold before the first update (no state): nothing to do
    c = Controls(Mode.HOLD)
    assert apply(fs(Action.HOLD), c).reason == "already there" and c.calls == []
    # GIVEN a refused Return: Land, and a refused Land: a kill
    c = Controls(Mode.MISSION, refuse=("rtl", "land"))
    assert apply(fs(Action.RTL), c).ok and [k[0] for k in c.calls] == ["rtl", "land", "kill"]
    assert not c.armed
