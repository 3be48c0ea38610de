"""Bad input never crashes the commander or the controller: random and non-finite values
through every request, while flying; motor commands stay finite and in [0, f_max]."""
import math
import random

import pytest

from sitl.api import MissionItem, Mode, OffboardSetpoint
from tests.flight_helpers import hover_at, run_for

BAD = (math.nan, math.inf, -math.inf, 0.0, -1.0, 1e9, -1e9, 3.0)


@pytest.mark.parametrize("seed", [4, 7, 11])
def test_garbage_requests_while_flying(seed):
    v = hover_at(5.0, settle=0.5)
    c = v.commander
    rnd = random.Random(seed)
    pick = lambda: rnd.choice(BAD) if rnd.random() < 0.6 else rnd.uniform(-50, 50)  # noqa
    fmax = v.model.f_max
    for i in range(300):
        k = rnd.randrange(10)
        if k == 0:
            c.goto(pick(), pick(), pick(), pick())
        elif k == 1:
            c.set_speed(pick())
        elif k == 2:
            c.takeoff(pick())
        elif k == 3:
            c.manual_control(pick(), pick(), pick(), pick())
        elif k == 4:
            c.offboard_setpoint(OffboardSetpoint(
                t_us=v.t_us, position_ned=(pick(), pick(), pick()) if rnd.random() < 0.3 else None,
                velocity_ned=(pick(), pick(), pick()) if rnd.random() < 0.3 else None,
                q_frd_ned=(pick(), pick(), pick(), pick()) if rnd.random() < 0.3 else None,
                body_rates_frd=(pick(), pick(), pick()) if rnd.random() < 0.2 else None,
                thrust=pick(), yaw=pick() if rnd.random() < 0.5 else None))
        elif k == 5:
            c.set_mode(rnd.choice(list(Mode)))
        elif k == 6:
            it = MissionItem(seq=0, frame=rnd.choice((0, 3, 5, 6, 2, 1)),
                             command=rnd.choice((16, 20, 21, 22, 178, 31)), param1=pick(),
                             param2=pick(), param4=pick(), x=rnd.randint(-2**31, 2**31 - 1),
                             y=rnd.randint(-2**31, 2**31 - 1), z=pick())
            c.mission_check(it)
            c.mission_set([it])
        elif k == 7:
            c.mission_set_current(rnd.randint(-3, 3))
            c.mission_start(rnd.choice((None, 0, 5)))
        elif k == 8:
            c.arm(rnd.random() < 0.5)
        else:
            for name, val in (("MPC_XY_CRUISE", pick()), ("MC_ROLL_P", pick())):
                v.params.set(name, val)     # out-of-range values are refused by the store
        run_for(v, 0.02)
        assert all(math.isfinite(f) and 0.0 <= f <= fmax for f in v.state.f_cmd), v.state.f_cmd
        assert all(math.isfinite(f) for f in v.controller.f)       # no NaN from the controller
        assert all(map(math.isfinite, v.controller.q_sp + (v.controller.thrust,)))
        assert all(math.isfinite(x) for x in v.state.pos_ned + v.state.v_ned), v.state.pos_ned
