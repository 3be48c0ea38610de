"""Same config, seed and timed inputs -> bit-identical trajectory at any speed.

The App runs in-process with its MAVLink nodes (instances 11 and 12, nobody listening) and
the ground-truth CSV log on; the only inputs are commander calls on a sim-time schedule
(`App.at`). Runs at 8x real time, at --speed max, and at max with a different chunk size
must write byte-identical CSV files and end in the same state.
"""
from sitl.app import App
from sitl.clock import MaxSpeedClock, RealTimeClock
from sitl.config import load_config

T_END_US = 12_000_000


def _fly(clock, instance, log_dir):
    cfg = load_config()
    app = App(cfg, clock, instance=instance, seed=7, log_dir=log_dir)
    v = app.slots[0].vehicle
    c = v.commander
    app.at(200_000, lambda: c.arm())
    app.at(300_000, lambda: c.takeoff(4.0))
    app.at(5_000_000, lambda: c.goto(3.0, -2.0, -5.0, 0.5))
    app.at(8_000_000, lambda: v.params.set("SIM_MOT3_LAMBDA", 0.85))
    reason = app.run_sync(until_us=T_END_US)
    assert reason == "duration reached"
    s = v.state
    final = (v.t_us, s.pos_ned, s.v_ned, s.q_frd_ned, s.omega_frd, s.f_actual, s.lam)
    csv = (app.run_dir / f"sysid{v.sysid}.csv").read_bytes()
    return final, csv


def test_trajectory_is_bit_identical_at_any_speed(tmp_path):
    fast_final, fast_csv = _fly(MaxSpeedClock(), 11, tmp_path / "max")
    rt_final, rt_csv = _fly(RealTimeClock(8.0), 12, tmp_path / "rt")
    odd_final, odd_csv = _fly(MaxSpeedClock(chunk_us=3000), 11, tmp_path / "odd")
    # the flight did something (climbed, moved, saw the fault) ...
    assert fast_final[0] == T_END_US
    assert fast_final[1][2] < -3.0 and abs(fast_final[1][0]) > 1.0, fast_final
    assert fast_final[6][2] == 0.85
    # ... and exactly the same thing at every speed and chunking
    assert rt_final == fast_final
    assert odd_final == fast_final
    assert rt_csv == fast_csv
    assert odd_csv == fast_csv
