"""The threat model's Zenoh example, tested (issue 15): with the default loopback config
any local process can publish on sitl/... keys and every subscriber gets it; with
configs/zenoh/loopback-acl.json5 subscribers still get the telemetry but a forged put from
another session is not routed on. Instance 165."""
import time

import pytest

zenoh = pytest.importorskip("zenoh")

from tests.emulator import REPO  # noqa: E402
from tests.hostile import run_emulator, stderr_of  # noqa: E402

pytestmark = pytest.mark.timeout(120)
INST = 165
PORT = 7447 + INST


def _client():
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{PORT}"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def _forged_reaches_subscriber(tmp_path, *args) -> tuple[bool, int]:
    """(a forged put from one local session reached another, telemetry samples seen)."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    with run_emulator(INST, tmp_path, "--no-log", "--state-dir", str(tmp_path / "st"),
                      *args, speed="1", zenoh=True) as proc:
        got = []
        end = time.monotonic() + 30
        while True:
            try:
                sub_s = _client()
                break
            except Exception:
                assert time.monotonic() < end and proc.poll() is None, stderr_of(proc)
                time.sleep(0.3)
        pub_s = _client()
        try:
            sub = sub_s.declare_subscriber("sitl/**", lambda s: got.append(
                (str(s.key_expr), s.payload.to_string())))
            end = time.monotonic() + 20
            while not any(k.endswith("/pose") for k, _ in got):
                assert time.monotonic() < end, stderr_of(proc)
                time.sleep(0.05)
            for _ in range(20):
                pub_s.put(f"sitl/{1 + INST}/status", '{"forged": true}')
                time.sleep(0.05)
            time.sleep(1.0)
            sub.undeclare()
        finally:
            pub_s.close()
            sub_s.close()
    return any("forged" in p for _k, p in got), sum(k.endswith("/pose") for k, _ in got)


@pytest.mark.slow
def test_acl_example_keeps_telemetry_and_drops_forged_puts(tmp_path):
    forged, poses = _forged_reaches_subscriber(tmp_path / "a")
    assert forged and poses > 10   # the default: loopback is trusted, anyone may publish
    conf = (REPO / "configs" / "zenoh" / "loopback-acl.json5").read_text()
    mine = tmp_path / "acl.json5"
    mine.write_text(conf.replace("tcp/127.0.0.1:7447", f"tcp/127.0.0.1:{PORT}"))
    forged, poses = _forged_reaches_subscriber(tmp_path / "b", "--zenoh-config", str(mine))
    assert poses > 10 and not forged
