"""Strangers cannot evict real clients (issue 15, defect 5), with the real emulator: a
client on a non-default port (its heartbeats from an ephemeral port) keeps its telemetry
while a sweeper sends HEARTBEATs from thousands of fresh source ports; with signing on, an
unsigned sweeper cannot even take a slot from a signed client. Instance 160."""
import socket
import threading
import time

import pytest

from pymavlink.dialects.v20 import common as mav
from sitl.client import vehicle_ports
from tests.hostile import run_emulator, stderr_of

pytestmark = pytest.mark.timeout(120)
INST = 160
KEY = bytes(range(50, 82))


class Peer:
    """A ground station on an ephemeral port: HEARTBEAT every 0.5 s, counts what comes."""

    def __init__(self, key: bytes | None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.mav = mav.MAVLink(None, srcSystem=245, srcComponent=190)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
        self.dest = ("127.0.0.1", vehicle_ports(INST)[0])
        self.next_hb = 0.0

    def rate(self, seconds: float) -> float:
        """Datagrams received per second of wall time over ``seconds``."""
        n, end = 0, time.monotonic() + seconds
        while time.monotonic() < end:
            if time.monotonic() >= self.next_hb:
                self.next_hb = time.monotonic() + 0.5
                self.sock.sendto(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(self.mav),
                                 self.dest)
            try:
                self.sock.recv(4096)
                n += 1
            except socket.timeout:
                pass
        return n / seconds


def sweep(stop: threading.Event, counter: list) -> None:
    """HEARTBEATs (unsigned) from fresh source ports, as fast as it goes (~1000/s)."""
    m = mav.MAVLink(None, srcSystem=66, srcComponent=1)
    data = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(m)
    dest = ("127.0.0.1", vehicle_ports(INST)[0])
    while not stop.is_set():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(data, dest)
        counter[0] += 1
        time.sleep(0.001)


@pytest.mark.parametrize("signed", [False, True])
def test_a_sweep_of_fresh_ports_does_not_evict_a_live_client(tmp_path, signed):
    args = ["--no-log", "--state-dir", str(tmp_path / "state")]
    if signed:
        (tmp_path / "key").write_bytes(KEY)
        args += ["--signing-key", str(tmp_path / "key")]
    with run_emulator(INST, tmp_path, *args, speed="1") as proc:
        peer = Peer(KEY if signed else None)
        end = time.monotonic() + 30
        while peer.rate(0.5) == 0:   # until the vehicle is up and knows this peer
            assert time.monotonic() < end and proc.poll() is None, stderr_of(proc)
        before = peer.rate(3.0)
        assert before > 100, (before, stderr_of(proc))
        stop, sent = threading.Event(), [0]
        th = threading.Thread(target=sweep, args=(stop, sent), daemon=True)
        th.start()
        try:
            peer.rate(1.0)
            during = peer.rate(4.0)
        finally:
            stop.set()
            th.join(5)
        assert sent[0] > 500, sent
        print(f"peer telemetry {before:.0f} -> {during:.0f} datagrams/s during a sweep of "
              f"{sent[0]} fresh ports")
        assert during > 0.6 * before, (before, during, sent[0])
        assert proc.poll() is None
