"""A client without the key cannot fill the disk (issue 15, defect 2), with the real
emulator: with --signing-key, unsigned PARAM_REQUEST_LISTs and commands from hundreds of
fresh source ports are answered at most LIST_GLOBAL_PER_S times a second in all, refused
frames are counted (a summary line), not logged; --log-max-mb caps the run's logs with one
line and the vehicle flies on. Instance 164."""
import socket
import threading
import time

import pytest

from pymavlink.dialects.v20 import common as mav
from sitl.client import vehicle_ports
from sitl.mavlink.params_proto import LIST_GLOBAL_PER_S
from tests.hostile import run_emulator, stderr_of, tlog_records, wait_for
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(120)
INST = 164
KEY = bytes(range(90, 122))
FLOOD_S = 8.0


def flood(stop: threading.Event, sent: list) -> None:
    m = mav.MAVLink(None, srcSystem=77, srcComponent=1)
    req = mav.MAVLink_param_request_list_message(1 + INST, 1).pack(m)
    arm = mav.MAVLink_command_long_message(1 + INST, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(m)
    dests = [("127.0.0.1", p) for p in vehicle_ports(INST)]
    k = 0
    while not stop.is_set():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:   # a fresh port each
            s.sendto(req if k % 3 else arm, dests[k % 2])
        k += 1
        sent[0] = k
        time.sleep(0.002)


def test_unsigned_flood_is_bounded_and_the_cap_holds(tmp_path):
    (tmp_path / "key").write_bytes(KEY)
    logs = tmp_path / "logs"
    with run_emulator(INST, tmp_path, "--signing-key", str(tmp_path / "key"), "--log-dir",
                      str(logs), "--log-max-mb", "0.3", "--state-dir", str(tmp_path / "st"),
                      speed="1") as proc:
        c = Client(INST)
        try:
            c.connect()
            stop, sent = threading.Event(), [0]
            th = threading.Thread(target=flood, args=(stop, sent), daemon=True)
            th.start()
            try:
                c.sleep(FLOOD_S)
            finally:
                stop.set()
                th.join(5)
            wait_for(lambda: "refused" in stderr_of(proc), 15.0, "the refused summary line")
            hb = c.heartbeats
            c.sleep(2.0)
            assert c.heartbeats > hb and not c.armed   # flies on; no unsigned arm
        finally:
            c.close()
    err = stderr_of(proc)
    run_dir = next(logs.glob(f"*-i{INST}"))
    sizes = {p.name: p.stat().st_size for p in run_dir.iterdir()}
    assert sum(sizes.values()) <= 300_000, sizes
    recs = tlog_records(run_dir / f"sysid{1 + INST}.tlog")
    lists = sum(1 for _ts, mid in recs if mid == 21)     # PARAM_REQUEST_LIST
    commands = sum(1 for _ts, mid in recs if mid == 76)  # COMMAND_LONG (all unsigned)
    assert sent[0] > 1000, sent
    assert commands == 0, commands                       # refused: not logged
    assert lists <= LIST_GLOBAL_PER_S * (FLOOD_S + 4), lists
    summary = [ln for ln in err.splitlines() if "refused" in ln and "frames" in ln]
    assert summary and len(summary) <= 3, err
    cap = [ln for ln in err.splitlines() if "log cap" in ln]
    assert len(cap) == 1, err
    print(f"flood of {sent[0]} datagrams: logs {sum(sizes.values())} B ({sizes}); "
          f"{lists} lists answered; {summary[-1]}")
