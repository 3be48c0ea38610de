"""Zenoh payload builders without a session: valid JSON with the documented fields, also
when a value is not finite (NaN/inf become null, never invalid JSON)."""
import json
import math

from sitl.api import VehicleState
from sitl.telemetry.zenoh_bridge import VehiclePublisher, dumps


class _V:
    def __init__(self, state):
        self.state = state


def _pub(state):
    p = VehiclePublisher.__new__(VehiclePublisher)  # payload builders need only .v
    p.v = _V(state)
    return p


def _strict(text):
    return json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))


def test_pose_and_motors_fields_round_trip():
    s = VehicleState(t_us=1_234_567, pos_ned=(1.5, -2.25, -10.0), v_ned=(0.1, 0.2, -0.3),
                     q_frd_ned=(0.9998, 0.01, -0.02, 0.003), euler=(0.02, -0.04, 3.1),
                     omega_frd=(0.5, -0.6, 0.7), lat_deg=47.397742123, lon_deg=8.545594456,
                     alt_amsl=498.0, f_cmd=(1.2, 1.3, 1.1, 1.25), f_actual=(1.2, 0.65, 1.1, 1.25),
                     lam=(1.0, 0.5, 1.0, 1.0))
    p = _pub(s)
    pose = _strict(p.pose_payload())
    assert pose["t"] == 1.234567
    assert pose["pos_ned"] == [1.5, -2.25, -10.0] and pose["v_ned"] == [0.1, 0.2, -0.3]
    assert pose["q"] == [0.9998, 0.01, -0.02, 0.003] and pose["euler"] == [0.02, -0.04, 3.1]
    assert pose["omega_frd"] == [0.5, -0.6, 0.7]
    assert abs(pose["lat"] - 47.397742123) < 1e-12 and abs(pose["lon"] - 8.545594456) < 1e-12
    motors = _strict(p.motors_payload())
    assert motors == {"t": 1.234567, "f_cmd": [1.2, 1.3, 1.1, 1.25],
                      "f_actual": [1.2, 0.65, 1.1, 1.25], "lam": [1.0, 0.5, 1.0, 1.0]}


def test_non_finite_values_become_null():
    s = VehicleState(pos_ned=(math.nan, 0.0, -1.0), v_ned=(math.inf, -math.inf, 0.0))
    pose = _strict(_pub(s).pose_payload())
    assert pose["pos_ned"] == [None, 0.0, -1.0] and pose["v_ned"] == [None, None, 0.0]
    assert _strict(dumps({"x": [1.0, math.nan]})) == {"x": [1.0, None]}
