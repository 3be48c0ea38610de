"""MAVLink 2 signing with the real emulator and pymavlink's signing (setup_signing) as the
client: signed commands and writes work, unsigned and replayed ones are refused and
reported, telemetry still flows. Instance 35."""
import pytest

from tests.emulator import emulator, output
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(120)
KEY = bytes(range(100, 132))


@pytest.fixture
def signed(tmp_path):
    keyfile = tmp_path / "key.hex"
    keyfile.write_text(KEY.hex() + "\n")
    with emulator(35, "--state-dir", str(tmp_path / "state"), "--signing-key", str(keyfile)) as p:
        c = Client(35)
        try:
            c.conn.setup_signing(KEY, sign_outgoing=True)
            c.connect()
            c.proc = p
            yield c
        finally:
            c.close()


def test_outgoing_frames_are_signed(signed):
    c = signed
    c.sleep(1.0)
    assert c.last["HEARTBEAT"].get_signed()
    assert len(c.last) > 8 and all(m.get_signed() for m in c.last.values()), \
        [t for t, m in c.last.items() if not m.get_signed()]  # every stream, fast-framed too
    assert c.conn.mav.signing.goodsig_count > 10 and c.conn.mav.signing.badsig_count == 0


def test_signed_commands_and_writes_work(signed):
    c = signed
    c.set_param("GF_MAX_HOR_DIST", 77.0)
    c.command(400, 1)
    c.wait(lambda: c.armed, 2.0, "armed")
    c.command(400, 0)
    c.wait(lambda: not c.armed, 2.0, "disarmed")


def test_unsigned_refused_and_reported_telemetry_flows(signed):
    c = signed
    c.conn.disable_signing()  # from here on an unsigned client, like a stranger
    n_acks = len(c.acks)
    t0 = c.t
    c.conn.mav.command_long_send(c.sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    c.conn.mav.param_set_send(c.sysid, 1, b"GF_MAX_HOR_DIST", 55.0, 9)
    c.sleep(2.0)
    assert len(c.acks) == n_acks  # no ACK: the command was dropped
    assert not c.armed
    c.wait(lambda: c.text_seen("Signing: refused", t0), 3.0, "refusal report")
    # unsigned telemetry requests are still answered
    assert c.get_param("GF_MAX_HOR_DIST") == 0.0
    hb = c.heartbeats
    c.sleep(2.0)
    assert c.heartbeats > hb


def test_replayed_command_refused(signed):
    c = signed
    frame = c.conn.mav.command_long_encode(c.sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(c.conn.mav)
    n0 = len(c.acks)
    c.conn.write(frame)
    c.wait(lambda: len(c.acks) > n0, 5.0, "ACK of the signed arm")
    assert c.acks[-1] == (400, 0)
    c.wait(lambda: c.armed, 2.0, "armed")
    c.command(400, 0)  # disarm (signed, fresh)
    c.wait(lambda: not c.armed, 2.0, "disarmed")
    n1 = len(c.acks)
    c.conn.write(frame)  # the captured arm frame again
    c.sleep(2.0)
    assert len(c.acks) == n1 and not c.armed
    assert c.text_seen("Signing: refused"), output(c.proc)


def test_bad_key_file_is_one_line(tmp_path):
    import subprocess
    import sys
    from tests.emulator import REPO
    bad = tmp_path / "k"
    bad.write_text("not a key")
    r = subprocess.run([sys.executable, "-m", "sitl", "run", "--instance", "35", "--no-zenoh",
                        "--no-log", "--signing-key", str(bad)], cwd=REPO, capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "signing key" in r.stderr


def test_unsigned_heartbeats_do_not_keep_the_data_link(signed):
    """With signing on, only a signed GCS HEARTBEAT proves the GCS is there."""
    c = signed
    c.set_param("COM_DL_LOSS_T", 5)
    c.sleep(2.0)  # signed heartbeats (the client sends one per sim second)
    assert not c.text_seen("Connection to ground station lost")
    c.conn.disable_signing()  # heartbeats keep coming, unsigned
    c.wait(lambda: c.text_seen("Connection to ground station lost"), 120.0, "loss")
