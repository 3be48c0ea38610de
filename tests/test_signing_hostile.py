"""Signing across restarts and against a clock pushed ahead, with the real emulator and
pymavlink's signing (issue 15, defect 3). Instance 159.

- a signed "arm" captured and replayed after a restart (SIGTERM, and kill -9 once the
  state had time to be saved) is refused: the stream stamps are restored;
- a signed frame 10 years ahead is refused and does not lock out new signed clients.
"""
import json
import os
import signal
import time

import pytest

from pymavlink.dialects.v20 import common as mav
from sitl.mavlink.signing import SigningPolicy, timestamp_now
from sitl.signing_state import SAVE_PERIOD_S
from tests.hostile import run_emulator, stderr_of
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(150)
KEY = bytes(range(7, 39))
INST = 159


def _signed_client():
    c = Client(INST)
    c.conn.setup_signing(KEY, sign_outgoing=True)
    c.connect()
    return c


@pytest.mark.parametrize("stop", ["sigterm", "kill9"])
def test_replay_after_restart_is_refused(tmp_path, stop):
    keyfile = tmp_path / "key.hex"
    keyfile.write_text(KEY.hex())
    args = ("--state-dir", str(tmp_path / "state"), "--signing-key", str(keyfile), "--no-log")
    with run_emulator(INST, tmp_path, *args, speed="1") as proc:
        c = _signed_client()
        try:
            frame = c.conn.mav.command_long_encode(c.sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0,
                                                   0).pack(c.conn.mav)
            n0 = len(c.acks)
            c.conn.write(frame)
            c.wait(lambda: len(c.acks) > n0 and c.armed, 5.0, "the signed arm")
            c.command(400, 0)
            c.wait(lambda: not c.armed, 3.0, "disarmed")
            if stop == "kill9":
                time.sleep(SAVE_PERIOD_S + 3.0)   # the periodic save (at least once a minute)
                os.kill(proc.pid, signal.SIGKILL)
            else:
                proc.send_signal(signal.SIGTERM)
            proc.wait(20)
        finally:
            c.close()
    saved = json.loads((tmp_path / "state" / f"instance-{INST}" / "signing.json").read_text())
    assert saved["streams"] and saved["timestamp"] > 0
    with run_emulator(INST, tmp_path, *args, speed="1") as proc:
        c = Client(INST)   # an attacker without the key, with the captured frame
        try:
            c.connect()
            n1 = len(c.acks)
            c.conn.write(frame)
            c.sleep(2.0)
            assert len(c.acks) == n1 and not c.armed, stderr_of(proc)
            assert c.text_seen("Signing: refused")
        finally:
            c.close()


def _frame(ts: int, srcsys: int = 200) -> bytes:
    m = mav.MAVLink(None, srcSystem=srcsys, srcComponent=1)
    m.signing.secret_key = KEY
    m.signing.sign_outgoing = True
    m.signing.timestamp = ts
    return mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(m)


def test_a_frame_far_ahead_is_refused_and_locks_nobody_out():
    p = SigningPolicy(KEY)
    ten_years = 10 * 365 * 86400 * 100_000
    assert p.verify(_frame(timestamp_now() + ten_years)) == "future"
    assert p.verify(_frame(timestamp_now(), srcsys=201)) is None     # a new client: fine
    assert p.verify(_frame(timestamp_now() + 3_000_000, srcsys=202)) is None  # 30 s: ok


def test_state_restores_only_for_the_same_key():
    p = SigningPolicy(KEY)
    assert p.verify(_frame(timestamp_now())) is None
    doc = json.loads(json.dumps(p.state()))
    q = SigningPolicy(KEY)
    assert q.restore(doc) and q.streams == p.streams
    assert q.verify(_frame(min(p.streams.values()))) == "replay"
    other = SigningPolicy(bytes(32))
    assert not other.restore(doc) and not other.streams
    assert not q.restore({"key_id": q.key_id(), "timestamp": "x", "streams": []})
