"""LiveState (the vehicle's per-tick state, derived fields computed on first read) gives
exactly what update_state gives, for the full and the simplified model."""
import dataclasses

import pytest

from sitl.api import VehicleState
from sitl.config import load_config
from sitl.model import frames
from sitl.vehicle import Vehicle

FIELDS = [f.name for f in dataclasses.fields(VehicleState)]


def _flying(model: str) -> Vehicle:
    v = Vehicle(load_config(overrides={"physics": {"model": model}}))
    v.run_until(100_000)
    assert v.commander.arm().ok
    v.commander.takeoff(5.0)
    return v


@pytest.mark.parametrize("model", ["full", "simplified"])
def test_live_state_equals_update_state_along_a_flight(model):
    v = _flying(model)
    seen_air = False
    for t_end in (150_000, 1_500_000, 1_500_001, 3_000_000, 3_020_000):
        v.run_until(t_end)
        ref = VehicleState()
        frames.update_state(v.model, v.home, ref, v.t_us)
        for name in FIELDS:
            assert getattr(v.state, name) == getattr(ref, name), (t_end, name)
        seen_air = seen_air or not ref.on_ground
    assert seen_air and v.state.pos_ned[2] < -1.0


def test_fields_read_late_keep_the_tick_they_belong_to():
    v = _flying("full")
    v.run_until(2_000_000)
    ref = VehicleState()
    frames.update_state(v.model, v.home, ref, v.t_us)
    st = v.state
    st.pos_ned  # only the eager part read on this tick
    v.run_until(2_001_000)  # the next tick refreshes: the lazy fields follow the new tick
    frames.update_state(v.model, v.home, ref, v.t_us)
    assert (st.lat_deg, st.lon_deg, st.alt_amsl) == (ref.lat_deg, ref.lon_deg, ref.alt_amsl)
    assert (st.accel_frd, st.euler, st.v_ned) == (ref.accel_frd, ref.euler, ref.v_ned)


def test_assigned_fields_hold_until_the_next_refresh():
    v = _flying("full")
    v.run_until(1_000_000)
    st = v.state
    lon, alt = st.lon_deg, st.alt_amsl
    st.lat_deg = 12.5
    st.euler = (0.1, 0.2, 0.3)
    assert (st.lat_deg, st.lon_deg, st.alt_amsl, st.euler) == (12.5, lon, alt, (0.1, 0.2, 0.3))
    v.tick()
    assert st.lat_deg != 12.5 and st.euler != (0.1, 0.2, 0.3)
    # and a LiveState built like a VehicleState keeps what it was given
    s = frames.LiveState(lat_deg=1.0, v_ned=(1.0, 2.0, 3.0), accel_frd=(0.0, 0.0, 1.0))
    assert (s.lat_deg, s.v_ned, s.accel_frd) == (1.0, (1.0, 2.0, 3.0), (0.0, 0.0, 1.0))


@pytest.mark.parametrize("model", ["full", "simplified"])
def test_snapshot_gives_the_pose_where_the_full_state_has_it(model):
    """snapshot() = (state_vector(), a 13-tuple with the pose at the places of FULL_STATE):
    what LiveState unpacks its pose from, whatever the model integrates."""
    from sitl.model.plant import plant_from_config
    m = plant_from_config(load_config(overrides={"physics": {"model": model}}))
    quat = (0.9, 0.1, -0.3, 0.2)
    m.set_state(pos_nwu=(1.0, -2.0, 30.0), quat=quat, v_b=(1.5, -0.5, 0.25),
                omega_b=(0.1, -0.2, 0.3))
    s, pose = m.snapshot()
    assert s == m.state_vector() and len(pose) == 13
    n = sum(c * c for c in quat) ** 0.5
    want = (1.0, -2.0, 30.0, *(c / n for c in quat), 0.1, -0.2, 0.3)
    assert pose[:7] + pose[10:] == pytest.approx(want, abs=1e-12)
    if model == "full":     # the state vector itself: nothing built on the tick
        assert pose is s
