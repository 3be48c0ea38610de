"""Land detection in OFFBOARD in the real emulator (issue 16, defect 7): a position setpoint
on the ground (D = 0) over MAVLink lands, reports IN_AIR on the way down (not LANDING),
then "Landing detected", ON_GROUND and the auto-disarm. Instance 84."""
import pytest

from tests.emulator import emulator, output
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(120)
IN_AIR, ON_GROUND, LANDING = 2, 1, 4   # MAV_LANDED_STATE


def test_offboard_setpoint_on_the_ground_lands_and_disarms(tmp_path):
    with emulator(84, "--state-dir", str(tmp_path), speed="2") as proc:
        c = Client(84)
        try:
            try:
                c.connect()
            except AssertionError:
                raise AssertionError(output(proc)) from None
            c.takeoff(3.0)
            n, e, _ = c.pos
            seen = set()

            def stream(d, until, sim_s, what):
                nxt = [0.0]

                def pred():
                    if c.t >= nxt[0]:
                        nxt[0] = c.t + 0.05
                        c.conn.mav.set_position_target_local_ned_send(
                            0, c.sysid, 1, 1, 2552, n, e, d, 0, 0, 0, 0, 0, 0, 0, 0)
                    seen.add(c.landed)
                    return until()
                return c.wait(pred, sim_s, what)
            t0 = c.t
            stream(-3.0, lambda: c.t > t0 + 1.0, 3.0, "a setpoint stream")
            c.set_mode("OFFBOARD")
            seen.clear()
            t1 = c.t
            stream(0.0, lambda: c.text_seen("Landing detected", t1), 15.0, "landing detected")
            assert LANDING not in seen and IN_AIR in seen, seen
            stream(0.0, lambda: not c.armed, 5.0, "auto-disarm")
            assert c.landed == ON_GROUND and c.mode == "OFFBOARD"
        finally:
            c.close()
