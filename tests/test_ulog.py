"""The ULog per flight (sitl/telemetry/ulog*.py), read back with pyulog and its tools: a
flight flown in-process with the logger on a `StrictView` (the interface alone), sampled
at the app's exact 100 Hz instants beside the truth CSV. No sockets."""
import math
import subprocess
import sys
from pathlib import Path

import pytest

pyulog = pytest.importorskip("pyulog")
from pyulog import ULog  # noqa: E402

from sitl.config import load_config  # noqa: E402
from sitl.telemetry import ulog_topics  # noqa: E402
from sitl.telemetry.flightlog import TruthCsv, read_truth  # noqa: E402
from sitl.telemetry.ulog import Topic, UlogWriter  # noqa: E402
from sitl.telemetry.ulog_logger import FlightUlog  # noqa: E402
from sitl.vehicle import Vehicle  # noqa: E402
from tests.mavlink_rig import StrictView  # noqa: E402

EPOCH_US = 1_700_000_000_000_000
FLIGHT_S = 30.0
TOOLS = Path(sys.executable).parent


def fly(tmp: Path, params: dict | None = None, until_s: float = FLIGHT_S, actions=None):
    """Take off to 5 m at 1 s, a parameter change at 6 s, motor 1 at 0.8 at 8 s, land at
    12 s (auto-disarm after touchdown); the logger and the truth CSV sampled together."""
    v = Vehicle(load_config(overrides={"params": params or {}}), instance=0)
    view = StrictView(v)
    ul = FlightUlog(tmp, view, EPOCH_US)
    csv = TruthCsv(tmp / "truth.csv", view)
    acts = actions or {
        100: lambda: (v.takeoff(5.0), v.arm()),
        600: lambda: v.params.set("MPC_XY_VEL_MAX", 7.0),
        800: lambda: v.set_fault(1, 0.8),
        1200: lambda: v.land(),
    }
    for k in range(int(until_s * 100) + 1):
        v.run_until(k * 10_000)
        if k in acts:
            acts[k]()
        csv.sample()
        ul.sample()
    ul.close()
    csv.close()
    return v, ul


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ulog")
    v, ul = fly(tmp)
    files = sorted(tmp.glob("*.ulg"))
    assert [p.name for p in files] == ["sysid1-1.ulg"], files
    return tmp, files[0], ULog(str(files[0]))


def test_header_flags_and_info(flight):
    _tmp, path, u = flight
    raw = path.read_bytes()
    assert raw[:7] == b"ULog\x01\x12\x35" and raw[7] == 1
    assert raw[16 + 2] == ord("B")          # the flag bits come first
    assert u.msg_info_dict["sys_name"] == "PX4"
    assert len(u.msg_info_dict["ver_sw"]) == 40
    assert u.msg_info_dict["sys_uuid"] and u.msg_info_dict["ver_hw"] == "PX4_SITL"
    assert not u.file_corruption


def test_every_topic_at_its_rate(flight):
    _tmp, _p, u = flight
    got = {d.name: d.data["timestamp"] for d in u.data_list}
    for topic, hz, _b in ulog_topics.TABLE:
        if topic.name in ("manual_control_setpoint", "sitl_motor_diagnosis"):
            continue  # no sticks, no estimator in this flight (tested below)
        assert topic.name in got, topic.name
        ts = got[topic.name]
        if hz:
            span = (ts[-1] - ts[0]) * 1e-6
            assert abs((len(ts) - 1) / span - hz) < 0.02 * hz, (topic.name, len(ts), span)
            assert set(ts[1:] - ts[:-1]) == {int(1e6 / hz)}, topic.name
        else:
            assert len(ts) >= 2, topic.name
    assert {"vehicle_status", "vehicle_land_detected", "home_position"} <= set(got)
    # the log spans arming to disarm
    st = u.get_dataset("vehicle_status").data
    assert st["arming_state"][0] == 2 and st["arming_state"][-1] == 1
    assert st["nav_state"][0] == 17            # AUTO_TAKEOFF
    assert 18 in set(st["nav_state"])          # AUTO_LAND


def test_local_position_is_the_truth_csv(flight):
    tmp, _p, u = flight
    lp = u.get_dataset("vehicle_local_position").data
    truth = read_truth(tmp / "truth.csv")
    row = {round(t * 1e6): i for i, t in enumerate(truth["t_s"])}
    assert len(lp["timestamp"]) > 500
    worst = 0.0
    for j, t in enumerate(lp["timestamp"]):
        i = row[int(t)]
        for a, b in (("x", "n"), ("y", "e"), ("z", "d")):
            worst = max(worst, abs(lp[a][j] - truth[b][i]))
    assert worst < 1e-6, worst
    assert min(lp["z"]) < -4.0          # it flew


def test_fault_and_thrust_in_the_truth_topic(flight):
    _tmp, _p, u = flight
    tr = u.get_dataset("sitl_truth").data
    t = tr["timestamp"]
    before = tr["lambda[0]"][t < 8_000_000]
    after = tr["lambda[0]"][t > 8_100_000]
    assert set(before) == {1.0} and all(abs(x - 0.8) < 1e-6 for x in after) and len(after)
    k = [i for i in range(len(t)) if t[i] > 9_000_000 and tr["f_cmd[0]"][i] > 0][0]
    assert tr["f_actual[0]"][k] == pytest.approx(0.8 * tr["f_cmd[0]"][k], rel=0.05)
    assert set(tr["wind_ned[0]"]) == {0.0}


def test_events_are_logged_messages_and_params_changes(flight):
    _tmp, _p, u = flight
    msgs = [(m.log_level_str(), m.message) for m in u.logged_messages]
    texts = [m for _l, m in msgs]
    assert "Armed" in texts and any("effectiveness 0.80" in m for m in texts)
    assert ("WARNING", "motor 1 effectiveness 0.80") in msgs
    assert any(m.startswith("Disarmed") for m in texts)
    assert u.initial_parameters["MPC_XY_VEL_MAX"] != 7.0
    changed = {(name, round(val, 3)) for _t, name, val in u.changed_parameters}
    assert ("MPC_XY_VEL_MAX", 7.0) in changed and ("SIM_MOT1_LAMBDA", 0.8) in changed
    assert isinstance(u.initial_parameters["SDLOG_MODE"], int)


def test_ulog_params_lists_the_parameters(flight):
    _tmp, path, u = flight
    p = subprocess.run([str(TOOLS / "ulog_params"), str(path)], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    lines = dict(line.split(",", 1) for line in p.stdout.split() if "," in line)
    assert "MC_ROLL_P" in lines and "SDLOG_MODE" in lines and len(lines) == len(u.initial_parameters)


def test_ulog2csv_writes_every_topic(flight, tmp_path):
    _tmp, path, u = flight
    p = subprocess.run([str(TOOLS / "ulog2csv"), "-o", str(tmp_path), str(path)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    names = {f.name for f in tmp_path.glob("*.csv")}
    assert "sysid1-1_vehicle_local_position_0.csv" in names
    assert len(names) == len(u.data_list)
    head = (tmp_path / "sysid1-1_vehicle_attitude_0.csv").read_text().splitlines()[0]
    assert head.split(",")[:3] == ["timestamp", "timestamp_sample", "q[0]"]


def test_size_of_ten_minutes_under_25_mb(flight):
    _tmp, path, u = flight
    span = (u.last_timestamp - u.start_timestamp) * 1e-6
    per_s = path.stat().st_size / span
    assert per_s * 600 < 25e6, per_s


def test_sdlog_mode_boot_and_off(tmp_path):
    off = tmp_path / "off"
    off.mkdir()
    fly(off, {"SDLOG_MODE": -1}, until_s=3.0)
    assert not list(off.glob("*.ulg"))
    boot = tmp_path / "boot"
    boot.mkdir()
    # boot until shutdown: one file from t = 0, through a disarm, to the end
    fly(boot, {"SDLOG_MODE": 2}, until_s=25.0)
    files = list(boot.glob("*.ulg"))
    assert len(files) == 1
    u = ULog(str(files[0]))
    assert u.start_timestamp == 0 and u.last_timestamp >= 24_900_000
    # per flight: two flights, two files
    two = tmp_path / "alone" / "two"     # no other run beside it
    two.mkdir(parents=True)
    v = Vehicle(load_config(), instance=0)
    ul = FlightUlog(two, StrictView(v), EPOCH_US)
    for k in range(800):
        v.run_until(k * 10_000)
        if k in (100, 500):
            v.arm()
        if k in (300, 700):
            v.disarm()
        ul.sample()
    ul.close()
    assert sorted(p.name for p in two.glob("*.ulg")) == ["sysid1-1.ulg", "sysid1-2.ulg"]
    entries = ul.entries()
    assert [e[1] for e in entries] == [p.stat().st_size for p, _s, _t in entries]
    assert entries[1][2] - entries[0][2] == 4      # time_utc 4 s apart (sim time)
    assert ul.erase() == 2 and not list(two.glob("*.ulg"))


def test_vehicle_command_from_the_frame_tap(tmp_path):
    from pymavlink.dialects.v20 import common as mav
    v = Vehicle(load_config(), instance=0)
    ul = FlightUlog(tmp_path, StrictView(v), EPOCH_US)
    v.arm()
    ul.sample()
    tx = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    frame = bytes(mav.MAVLink_command_long_message(1, 1, 176, 0, 1.0, 6.0, 0, 0, 0, 0, 0)
                  .pack(tx))
    ul.frame(frame, v.t_us)
    ul.frame(b"\xfd\x01", v.t_us)      # garbage is ignored
    ul.close()
    u = ULog(str(tmp_path / "sysid1-1.ulg"))
    vc = u.get_dataset("vehicle_command").data
    assert list(vc["command"]) == [176] and vc["param2"][0] == 6.0
    assert vc["source_system"][0] == 255 and vc["source_component"][0] == 190


def test_writer_formats_and_limits(tmp_path):
    with pytest.raises(ValueError):
        Topic("x", [("float", "a")])           # timestamp first
    t = Topic("t", [("uint64_t", "timestamp"), ("float[3]", "v"), ("bool", "b")])
    assert t.format == "t:uint64_t timestamp;float[3] v;bool b;"
    assert t.field_names() == ["timestamp", "v[0]", "v[1]", "v[2]", "b"]
    w = UlogWriter(tmp_path / "w.ulg", 5)
    w.definitions([t], {"sys_name": "PX4", "big": 1 << 31, "f": 1.5}, [("P", 3, True)])
    mid = w.subscribe(t)
    w.data(t, mid, (10, 1.0, 2.0, math.nan, True))
    w.log(7, 10, "x" * 5000)                   # long texts are cut, not refused
    w.close()
    u = ULog(str(tmp_path / "w.ulg"))
    assert u.msg_info_dict["big"] == 1 << 31 and u.msg_info_dict["f"] == 1.5
    assert u.initial_parameters["P"] == 3 and u.start_timestamp == 5
    assert len(u.logged_messages[0].message) == 1000


def test_plot_flight_reads_a_ulog(flight, tmp_path):
    pytest.importorskip("matplotlib")
    import importlib.util
    tool = Path(__file__).resolve().parent.parent / "tools" / "plot_flight.py"
    spec = importlib.util.spec_from_file_location("plot_flight", tool)
    pf = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(pf)
    tmp, path, _u = flight
    c = pf.read_ulog(path)
    truth = read_truth(tmp / "truth.csv")
    row = {round(t * 1e6): i for i, t in enumerate(truth["t_s"])}
    for k in range(0, len(c["t_s"]), 97):
        i = row[round(c["t_s"][k] * 1e6)]
        assert abs(c["d"][k] - truth["d"][i]) < 1e-9
        assert abs(c["yaw"][k] - truth["yaw"][i]) < 1e-5 and c["mode"][k] == truth["mode"][i]
    p = subprocess.run([sys.executable, str(tool), str(path), "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in tmp_path.glob("*.png")) == [
        f"sysid1-1-{n}.png" for n in ("attitude", "lambda", "motors", "position")]


def test_a_failing_topic_never_reaches_the_vehicle(tmp_path, monkeypatch):
    def broken(v, s):
        raise ZeroDivisionError("a bug in a builder")
    t, hz, _b = ulog_topics.BY_NAME["vehicle_attitude"]
    monkeypatch.setattr(ulog_topics, "TABLE", tuple(
        (tt, h, broken if tt is t else b) for tt, h, b in ulog_topics.TABLE))
    v, ul = fly(tmp_path, until_s=3.0)
    assert ul.errors > 0 and v.armed          # the vehicle flew on
    assert ULog(str(tmp_path / "sysid1-1.ulg")).get_dataset("sitl_truth")


def test_truth_wind_in_the_ulog_and_the_csv(tmp_path):
    """The true wind (4 m/s from the north, SIM_WIND_*) in sitl_truth and in the truth
    CSV, sample for sample."""
    fly(tmp_path, params={"SIM_WIND_SPD": 4.0, "SIM_WIND_DIR": 0.0}, until_s=3.0)
    u = ULog(str(sorted(tmp_path.glob("*.ulg"))[0]))
    tr = u.get_dataset("sitl_truth").data
    csv = read_truth(tmp_path / "truth.csv")
    row = {round(t * 1e6): i for i, t in enumerate(csv["t_s"])}
    k = [i for i, t in enumerate(tr["timestamp"]) if t >= 2_500_000][0]
    assert (tr["wind_ned[0]"][k], tr["wind_ned[1]"][k]) == pytest.approx((-4.0, 0.0), abs=1e-5)
    i = row[int(tr["timestamp"][k])]
    assert (csv["wind_n"][i], csv["wind_e"][i]) == pytest.approx((-4.0, 0.0), abs=1e-5)
