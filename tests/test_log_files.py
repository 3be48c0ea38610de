"""Per-run flight logs of a real `sitl run`: the .tlog reads with pymavlink's mavlogdump.py
(timestamps spaced in sim time), the ground-truth CSV has every sample of the flight, and
tools/plot_flight.py draws it. Instance 16."""
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from sitl.client import VehicleClient
from sitl.telemetry.flightlog import COLUMNS, read_truth
from tests.emulator import REPO, api_port, emulator, output

INST = 16
SYSID = 1 + INST
DURATION = 12.0


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    logs = tmp_path_factory.mktemp("logs")
    m = VehicleClient(api_port(INST), SYSID)
    try:
        with emulator(INST, "--duration", str(DURATION), speed="5", log_dir=str(logs)) as proc:
            m.connect(timeout_real=10, home=False)
            nan = float("nan")
            m.send_command(22, 0, 0, 0, nan, nan, nan, 3.0)   # takeoff to 3 m
            m.send_command(400, 1)                             # arm
            rc = proc.wait(30)   # --duration ends the run by itself
            assert rc == 0, output(proc)
    finally:
        m.close()
    dirs = list(logs.glob(f"*-i{INST}"))
    assert len(dirs) == 1, list(logs.iterdir())
    return dirs[0]


def test_run_folder_contents(run_dir):
    names = {p.name for p in run_dir.iterdir()}
    assert {f"sysid{SYSID}.tlog", f"sysid{SYSID}.csv", f"sysid{SYSID}-events.csv"} <= names


def test_tlog_reads_with_mavlogdump(run_dir):
    tlog = run_dir / f"sysid{SYSID}.tlog"
    # installed beside the interpreter by pymavlink (the venv's bin/ may not be on PATH)
    tool = shutil.which("mavlogdump.py") or str(Path(sys.executable).parent / "mavlogdump.py")
    p = subprocess.run([sys.executable, tool, "--types", "HEARTBEAT,COMMAND_ACK,COMMAND_LONG",
                        str(tlog)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "HEARTBEAT" in p.stdout and "COMMAND_ACK" in p.stdout
    assert "COMMAND_LONG" in p.stdout  # frames received are logged too
    # record timestamps are launch time + sim time: heartbeats 1 s apart although the
    # run went at 5x
    log = mavutil.mavlink_connection(str(tlog))
    ts = []
    while True:
        msg = log.recv_match(type="HEARTBEAT")
        if msg is None:
            break
        if msg.get_srcSystem() == SYSID and msg.get_srcComponent() == 1:  # not the camera's
            ts.append(msg._timestamp)
    assert len(ts) >= DURATION - 1
    gaps = [b - a for a, b in zip(ts, ts[1:])]
    assert all(abs(g - 1.0) < 0.05 for g in gaps), gaps
    assert abs(ts[0] - time.time()) < 3600  # a real date


def test_truth_csv_has_every_sample(run_dir):
    path = run_dir / f"sysid{SYSID}.csv"
    header = path.read_text().splitlines()[0].split(",")
    assert tuple(header) == COLUMNS
    c = read_truth(path)
    n = int(DURATION * 125) + 1  # 125 Hz (8 ms, 2 steps) from t = 0 to the end inclusive
    assert len(c["t_s"]) == n
    assert all(abs((b - a) - 0.008) < 1e-9 for a, b in zip(c["t_s"], c["t_s"][1:]))
    assert min(c["d"]) < -2.0, "the vehicle did not climb"
    assert c["armed"][0] == 0 and max(c["armed"]) == 1
    assert len(set(c["mode"])) >= 2  # e.g. HOLD -> TAKEOFF -> HOLD
    assert all(abs(x - 1.0) < 1e-12 for i in (1, 2, 3, 4) for x in c[f"lam{i}"])
    assert max(c["f_cmd1"]) > 0.5


def test_plot_flight_writes_pngs(run_dir, tmp_path):
    p = subprocess.run([sys.executable, str(REPO / "tools" / "plot_flight.py"), str(run_dir),
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    for part in ("position", "attitude", "motors", "lambda"):
        png = tmp_path / f"sysid{SYSID}-{part}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_truth_rows_are_the_one_row_format(run_dir):
    """The writer formats a row in three parts, the slow columns (lambda, the estimator,
    wind) only when they changed: every line is still exactly `format_row` of its values,
    and each float field reads back to a double that prints as the same text (the
    shortest exact form: nothing is rounded)."""
    from sitl.telemetry.flightlog import format_row
    lines = (run_dir / f"sysid{SYSID}.csv").read_bytes().decode().splitlines()[1:]
    assert len(lines) > 1000
    ints = {2, 3, 23} | set(range(44, 49))
    for line in lines:
        f = line.split(",")
        assert len(f) == len(COLUMNS)
        vals = tuple(f[k] if k == 1 else int(f[k]) if k in ints else float(f[k])
                     for k in range(len(f)))
        assert format_row(vals) == (line + "\n").encode()


def test_truth_row_non_finite_and_numpy_values():
    """NaN and inf (no JSON number) are written as Python reads them; numpy scalars as
    their values; integers stay integers."""
    import numpy as np

    from sitl.telemetry.flightlog import fields, format_row
    assert fields((1.0, float("nan"), 2, float("-inf"), 0.1)) == b"1.0,nan,2,-inf,0.1"
    assert fields((np.float64(0.25), np.int64(3), 1e-7)) == b"0.25,3,1e-7"
    row = format_row((0.008, "HOLD") + (1,) * (len(COLUMNS) - 2))
    assert row.startswith(b"0.008,HOLD,1,1,") and row.endswith(b",1\n")
