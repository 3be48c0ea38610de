"""The shared log file handling (sitl/telemetry/logfile.py), no sockets: a write error
(/dev/full) stops that log with one line and nothing else; the run's cap stops every log
before the record that would pass it; records are written whole; close never raises; the
app closes every part although one fails."""
import os
from pathlib import Path

import pytest

from sitl.telemetry.flightlog import EventCsv, TruthCsv, read_truth
from sitl.telemetry.logfile import FLUSH_PERIOD_S, LogSet
from sitl.telemetry.tlog import TlogWriter
from sitl.vehicle import Vehicle
from tests.mavlink_rig import Rig

DEV_FULL = Path("/dev/full")


def _lines():
    out = []
    return out, out.append


@pytest.mark.skipif(not DEV_FULL.exists(), reason="needs /dev/full")
def test_write_error_stops_that_log_only(tmp_path):
    lines, warn = _lines()
    logs = LogSet(0, warn)
    v = Vehicle(Rig().cfg, instance=1)
    bad = TruthCsv(DEV_FULL, v, logs)
    good = TruthCsv(tmp_path / "ok.csv", v, logs)
    ev = EventCsv(tmp_path / "ev.csv", logs)
    for k in range(5):
        v.run_until((k + 1) * 10_000)
        bad.sample()
        good.sample()
    logs.poll(now=1e9)     # the periodic flush: the error shows here
    bad.sample()           # a stopped log takes records silently
    logs.poll(now=2e9)
    assert len(lines) == 1 and "No space left on device" in lines[0] and "/dev/full" in lines[0]
    assert not bad.open and good.open and logs.errors == 1
    ev(type("E", (), {"t_us": 1, "severity": type("S", (), {"name": "INFO"}), "kind": "k",
                      "text": "hello"})())
    logs.close()
    assert len(read_truth(tmp_path / "ok.csv")["t_s"]) == 5
    assert (tmp_path / "ev.csv").read_text().splitlines()[-1] == "1e-06,INFO,k,hello"


def test_events_are_written_through(tmp_path):
    logs = LogSet(0, print)
    ev = EventCsv(tmp_path / "ev.csv", logs)
    ev(type("E", (), {"t_us": 2_000_000, "severity": type("S", (), {"name": "CRITICAL"}),
                      "kind": "crash", "text": "crash detected"})())
    # on disk before any flush or close: a kill -9 now keeps it
    assert (tmp_path / "ev.csv").read_bytes().endswith(b"2.0,CRITICAL,crash,crash detected\r\n")
    logs.close()


def test_periodic_flush_and_whole_records(tmp_path):
    t = [0.0]
    logs = LogSet(0, print, clock=lambda: t[0])
    tl = TlogWriter(tmp_path / "x.tlog", 0, logs)
    for k in range(100):
        tl.write(bytes([0xFE, 0, k, 1, 1, 0, 0, 0]), k)
    assert os.path.getsize(tmp_path / "x.tlog") == 0      # buffered
    t[0] = FLUSH_PERIOD_S / 2
    logs.poll()
    assert os.path.getsize(tmp_path / "x.tlog") == 0
    t[0] = FLUSH_PERIOD_S
    logs.poll()
    assert os.path.getsize(tmp_path / "x.tlog") == 100 * 16
    logs.close()


def test_cap_stops_every_log_before_the_record_that_passes_it(tmp_path):
    lines, warn = _lines()
    logs = LogSet(1000, warn)
    a = TlogWriter(tmp_path / "a.tlog", 0, logs)
    b = TlogWriter(tmp_path / "b.tlog", 0, logs)
    frame = bytes([0xFE, 0, 0, 1, 1, 0, 0, 0])   # 8 + 8 = 16 B per record
    for k in range(40):
        a.write(frame, k)
    logs.poll(now=1e9)
    for k in range(40):
        b.write(frame, k)
    logs.close()
    sa, sb = (os.path.getsize(tmp_path / n) for n in ("a.tlog", "b.tlog"))
    assert sa == 640 and sb == 352 and sa + sb <= 1000 and sb % 16 == 0
    assert len(lines) == 1 and "log cap of 0.001 MB" in lines[0]
    assert not a.open and not b.open


def test_unopenable_log_is_one_line(tmp_path):
    lines, warn = _lines()
    logs = LogSet(0, warn)
    tl = TlogWriter(tmp_path / "missing" / "x.tlog", 0, logs)
    tl.write(b"\xfe" + bytes(7), 0)
    logs.close()
    assert len(lines) == 1 and "No such file" in lines[0] and not tl.open


def test_app_close_closes_every_part_although_one_fails(tmp_path):
    from sitl.app import App
    from sitl.clock import make_clock
    lines = []

    class Out:
        def write(self, s):
            lines.append(s)

        def flush(self):
            pass

    app = App(Rig().cfg, make_clock(None, 1), instance=1, mavlink=False, log_dir=tmp_path,
              out=Out(), state_dir=tmp_path / "state")
    closed = []

    class Boom:
        def close(self):
            raise OSError(28, "No space left on device")

    app.slots[0].closers.insert(0, Boom())
    app.slots[0].persist.close = lambda: closed.append("persist")
    app.run_sync(until_us=100_000)
    assert closed == ["persist"]
    assert any("closing log" in s and "No space" in s for s in lines), lines
    assert all(not f.open for f in app.logs.files)
