"""Log download (LOG_*) and the MAVLink shell (SERIAL_CONTROL) as protocols: bytes fed to
a real node (tests/mavlink_rig.py) on the interface alone, the logs of a real flight
written by the real ULog logger. No sockets."""
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.signing import SigningPolicy
from sitl.telemetry.ulog_logger import FlightUlog
from tests.mavlink_rig import Rig, StrictView, of_type

SHELL = mav.SERIAL_CONTROL_DEV_SHELL


def flown_rig(flights: int = 2, strict: bool = True) -> tuple[Rig, FlightUlog]:
    """A rig whose vehicle has flown ``flights`` short flights (arm 1.5 s, disarm)."""
    rig = Rig(instance=2, strict=strict)
    ul = FlightUlog(rig.tmp, StrictView(rig.vehicle), 1_700_000_000_000_000)
    rig.node.logs.source = ul
    v = rig.vehicle
    for _ in range(flights):
        v.arm()
        step(rig, ul, 1.5)
        v.disarm()
        step(rig, ul, 0.2)
    return rig, ul


def step(rig, ul, seconds):
    v = rig.vehicle
    for _ in range(int(seconds * 100)):
        v.run_until(v.t_us + 10_000)
        ul.sample()
        rig.node.poll()


@pytest.fixture
def tmp_rig(tmp_path, monkeypatch):
    run = tmp_path / "logs" / "run"     # a run folder in a log folder of its own
    run.mkdir(parents=True)
    monkeypatch.setattr(Rig, "tmp", run, raising=False)
    return run


def pump(rig, want, timeout_s=10.0):
    """Poll the node until ``want(replies so far)`` or the timeout (wall: it paces)."""
    got = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        rig.node.poll()
        got += rig.replies()
        rig.drain()
        if want(got):
            break
    return got


def request_list(rig, start=0, end=0xFFFF):
    rig.drain()
    rig.feed(rig.frame(mav.MAVLink_log_request_list_message(rig.sysid, 1, start, end)))
    return pump(rig, lambda g: len(of_type(g, "LOG_ENTRY")) and
                of_type(g, "LOG_ENTRY")[-1].id == of_type(g, "LOG_ENTRY")[-1].last_log_num)


def download(rig, log_id, ofs, count, timeout_s=10.0):
    rig.drain()
    rig.feed(rig.frame(mav.MAVLink_log_request_data_message(rig.sysid, 1, log_id, ofs, count)))
    got = pump(rig, lambda g: any(m.count < 90 for m in of_type(g, "LOG_DATA")) or
               sum(m.count for m in of_type(g, "LOG_DATA")) >= count, timeout_s)
    return of_type(got, "LOG_DATA")


def test_list_without_logs_says_none():
    rig = Rig(instance=2)
    entries = of_type(request_list(rig), "LOG_ENTRY")
    assert len(entries) == 1 and entries[0].num_logs == 0 and entries[0].size == 0


def test_list_download_and_ids(tmp_rig):
    rig, ul = flown_rig()
    files = ul.entries()
    entries = of_type(request_list(rig), "LOG_ENTRY")
    assert [e.id for e in entries] == [0, 1]
    assert all(e.num_logs == 2 and e.last_log_num == 1 for e in entries)
    assert [e.size for e in entries] == [size for _p, size, _t in files]
    assert entries[0].time_utc >= 1_700_000_000
    # a clamped range: from 5 to 9 lists the last one
    assert [e.id for e in of_type(request_list(rig, 5, 9), "LOG_ENTRY")] == [1]
    # the whole of log 1, byte for byte, in 90-byte pieces with their offsets
    path, size, _t = files[1]
    data = download(rig, 1, 0, 0xFFFFFFFF)
    assert [d.ofs for d in data] == list(range(0, size, 90))
    assert b"".join(bytes(d.data[:d.count]) for d in data) == path.read_bytes()
    # a part: 200 bytes from 1000
    part = download(rig, 1, 1000, 200)
    assert [(d.ofs, d.count) for d in part] == [(1000, 90), (1090, 90), (1180, 20)]
    # an offset past the end: one empty LOG_DATA
    past = download(rig, 1, size + 10, 90)
    assert [(d.ofs, d.count) for d in past] == [(size + 10, 0)]


def test_bad_ids_and_order_get_no_answer(tmp_rig):
    rig, _ul = flown_rig(1)
    # data before any list: nothing (PX4)
    assert download(rig, 0, 0, 90, 0.3) == []
    request_list(rig)
    assert download(rig, 7, 0, 90, 0.3) == []          # no log 7: nothing
    assert len(download(rig, 0, 0, 90)) == 1      # still serving after that
    # END stops a transfer and forgets the list
    rig.feed(rig.frame(mav.MAVLink_log_request_data_message(rig.sysid, 1, 0, 0, 0xFFFFFFFF)))
    rig.feed(rig.frame(mav.MAVLink_log_request_end_message(rig.sysid, 1)))
    rig.drain()     # what went out at once, before the END
    assert of_type(pump(rig, lambda g: False, 0.2), "LOG_DATA") == []
    assert download(rig, 0, 0, 90, 0.3) == []
    # another system's request: ignored
    rig.feed(rig.frame(mav.MAVLink_log_request_list_message(rig.sysid + 1, 1, 0, 0xFFFF)))
    assert of_type(pump(rig, lambda g: False, 0.2), "LOG_ENTRY") == []


def test_erase_keeps_the_log_being_written(tmp_rig):
    rig, ul = flown_rig(2)
    rig.vehicle.arm()
    step(rig, ul, 0.5)          # a third flight, being logged
    assert len(of_type(request_list(rig), "LOG_ENTRY")) == 3
    rig.feed(rig.frame(mav.MAVLink_log_erase_message(rig.sysid, 1)))
    entries = of_type(request_list(rig), "LOG_ENTRY")
    assert len(entries) == 1 and entries[0].num_logs == 1
    assert [p.name for p in rig.tmp.glob("*.ulg")] == ["sysid3-3.ulg"]


def test_earlier_runs_are_listed_first(tmp_rig):
    old = tmp_rig.parent / "older-run"
    old.mkdir()
    (old / "sysid3-1.ulg").write_bytes(b"ULog" + bytes(100))
    (old / "sysid4-1.ulg").write_bytes(b"other vehicle")
    rig, ul = flown_rig(1)
    entries = of_type(request_list(rig), "LOG_ENTRY")
    assert [e.size for e in entries] == [104, ul.entries()[1][1]]
    assert b"".join(bytes(d.data[:d.count]) for d in download(rig, 0, 0, 1000)) == \
        b"ULog" + bytes(100)


# --- the shell ----------------------------------------------------------------------------

def shell(rig, text: str, poll_s: float = 0.0) -> str:
    """Send ``text`` as SERIAL_CONTROL (70-byte pieces, the last one asking for an answer,
    as MAVSDK sends); return the text of the replies."""
    rig.drain()
    raw = text.encode()
    pieces = [raw[i:i + 70] for i in range(0, len(raw), 70)] or [b""]
    got = []
    for k, p in enumerate(pieces):
        flags = mav.SERIAL_CONTROL_FLAG_RESPOND if k == len(pieces) - 1 else 0
        got += rig.send(mav.MAVLink_serial_control_message(
            SHELL, flags, 0, 0, len(p), list(p.ljust(70, b"\0"))))
        rig.last_sent = rig.all_sent()     # everything the node sent, to every peer
        rig.drain()
    if poll_s:
        end = rig.vehicle.t_us + int(poll_s * 1e6)
        while rig.vehicle.t_us < end:
            rig.vehicle.run_until(rig.vehicle.t_us + 10_000)
            rig.node.poll()
            got += rig.replies()
            rig.drain()
    msgs = of_type(got, "SERIAL_CONTROL")
    assert all(m.flags == mav.SERIAL_CONTROL_FLAG_REPLY and m.device == SHELL for m in msgs)
    assert all(m.count <= 70 for m in msgs)
    return "".join(bytes(m.data[:m.count]).decode() for m in msgs)


def test_shell_prompt_echo_and_unknown():
    rig = Rig(instance=2, strict=True)
    assert shell(rig, "\n") == "\nnsh> "
    out = shell(rig, "frobnicate 3\n")
    assert out == "frobnicate 3\nnsh: frobnicate: command not found\nnsh> "
    assert "commander" in shell(rig, "help\n")


def test_shell_ver_and_param(tmp_rig):
    rig = Rig(instance=2, strict=True)
    out = shell(rig, "ver all\n")
    assert "HW arch: PX4_SITL" in out and "PX4 git-hash:" in out and out.endswith("nsh> ")
    out = shell(rig, "param show MPC_XY_VEL*\n")
    assert "MPC_XY_VEL_MAX [" in out and "MC_ROLL_P" not in out and "parameters used" in out
    rig.drain()
    out = shell(rig, "param set MPC_XY_VEL_MAX 5.5\n")
    assert "MPC_XY_VEL_MAX: curr: 12.0000 -> new: 5.5000" in out
    assert rig.vehicle.params["MPC_XY_VEL_MAX"] == 5.5
    pv = [m for m in of_type(rig.last_sent, "PARAM_VALUE") if m.param_id == "MPC_XY_VEL_MAX"]
    assert pv and pv[-1].param_value == 5.5          # broadcast as PARAM_SET does
    assert "ERROR" in shell(rig, "param set MPC_XY_VEL_MAX 1e9\n")   # out of range
    assert rig.vehicle.params["MPC_XY_VEL_MAX"] == 5.5
    assert "not found" in shell(rig, "param set NO_SUCH 1\n")
    assert "-> new: 12.0000" in shell(rig, "param reset MPC_XY_VEL_MAX\n")
    assert shell(rig, "param set X\n").count("Usage: param") == 1


def test_shell_commander_failure_listener_sitl():
    rig = Rig(instance=2, strict=True)
    v = rig.vehicle
    assert shell(rig, "commander mode auto:takeoff\n").endswith("nsh> ")
    assert shell(rig, "commander arm\n") == "commander arm\nnsh> " and v.armed
    assert "Usage: commander" in shell(rig, "commander fly\n")
    assert "Unsupported mode" in shell(rig, "commander mode acro\n")
    assert shell(rig, "failure motor off -i 2\n") == "failure motor off -i 2\nnsh> "
    rig.run(0.1)
    assert v.state.lam[1] == 0.0
    shell(rig, "failure motor ok -i 2\n")
    rig.run(0.1)
    assert v.state.lam[1] == 1.0
    assert "not supported" in shell(rig, "failure gps off\n")
    assert "Usage: failure" in shell(rig, "failure motor off -i x\n")
    out = shell(rig, "listener vehicle_attitude -n 3\n", poll_s=0.2)
    assert out.count("TOPIC: vehicle_attitude") == 3 and out.endswith("nsh> ")
    assert "    q: [" in out
    assert "did not match" in shell(rig, "listener nope\n")
    out = shell(rig, "sitl\n")
    assert "lambda" in out and "wind_ned" in out
    assert "CPU usage:" in shell(rig, "top\n")
    assert shell(rig, "commander disarm -f\n").endswith("nsh> ") and not v.armed


def test_shell_long_lines_and_control_chars():
    rig = Rig(instance=2, strict=True)
    out = shell(rig, "param show " + "A" * 100 + "\n")        # two messages
    assert out.endswith("nsh> ") and "parameters used" in out
    assert shell(rig, "ver\x7f\x7f\x7fhelp\n").count("Builtin Apps") == 1
    assert shell(rig, "x" * 2000 + "\n").endswith("nsh> ")    # cut, not a crash
    # a reply from someone else's shell is not input
    rig.drain()
    got = rig.send(mav.MAVLink_serial_control_message(
        SHELL, mav.SERIAL_CONTROL_FLAG_REPLY, 0, 0, 5, list(b"help\n".ljust(70, b"\0"))))
    assert of_type(got, "SERIAL_CONTROL") == []


def test_shell_needs_a_signature_with_signing():
    rig = Rig(instance=2, strict=True)
    key = bytes(range(32))
    rig.node.signing = SigningPolicy(key)
    assert shell(rig, "commander arm\n") == ""       # unsigned: dropped
    assert not rig.vehicle.armed
    rig.tx.signing.secret_key = key
    rig.tx.signing.sign_outgoing = True
    rig.tx.signing.link_id = 0
    rig.tx.signing.timestamp = rig.node.signing.now() + 1
    assert "commander arm" in shell(rig, "commander arm\n") and rig.vehicle.armed


def test_download_cpu_cost_per_megabyte(tmp_rig):
    """The emulator's CPU per MB served (process time, so a loaded machine does not count):
    1 MB/s must cost well under a core (here < 30 %), the encoding and the taps included."""
    rig, ul = flown_rig(0)
    big = rig.tmp / "sysid3-9.ulg"
    big.write_bytes(bytes(range(256)) * 8192)          # 2 MiB
    ul.files.append((big, 0))
    request_list(rig)
    for link in rig.node.links:
        link.sink = lambda d, a: None                  # the bytes go nowhere: cost only
    got = [0]
    rig.link.sink = lambda d, a: got.__setitem__(0, got[0] + 1)
    c0 = time.process_time()
    rig.feed(rig.frame(mav.MAVLink_log_request_data_message(rig.sysid, 1, 0, 0, 0xFFFFFFFF)))
    while rig.node.logs._send is not None and rig.node.logs._send.get("active"):
        rig.node.poll()
    cpu = time.process_time() - c0
    n = len(big.read_bytes())
    assert got[0] >= n // 90
    per_mb = cpu / (n / 1e6)
    print(f"\nlog download: {per_mb * 1e3:.0f} ms CPU per MB ({n} B, {got[0]} frames)")
    assert per_mb < 0.3, per_mb
