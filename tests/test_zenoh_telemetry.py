"""Zenoh telemetry of a real `sitl run` process, read from this (another) process with the
real zenoh library: key space, rates in sim and wall time, payload contents, and that a
state change (arming, a lambda fault) shows up on status/faults/events. Instance 15."""
import json
import os
import socket
import threading
import time
from collections import defaultdict
from pathlib import Path

import pytest
import zenoh

from sitl.client import VehicleClient, mavlink
from tests.emulator import api_port, emulator, output

INST = 15
SYSID = 1 + INST


def _subscriber():
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{7447 + INST}"]')
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def _sockets_of(pid):
    """(protocol, local ip, port, tcp state) of every inet socket the process holds, from
    /proc (fd -> socket inode -> /proc/net/{tcp,udp}{,6})."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for proto in ("tcp", "udp", "tcp6", "udp6"):
        for line in Path(f"/proc/{pid}/net/{proto}").read_text().splitlines()[1:]:
            f = line.split()
            if f[9] not in inodes:
                continue
            addr, port = f[1].split(":")
            if len(addr) == 8:
                ip = socket.inet_ntop(socket.AF_INET, bytes.fromhex(addr)[::-1])
            else:
                raw = bytes.fromhex(addr)
                ip = socket.inet_ntop(socket.AF_INET6, b"".join(raw[i:i + 4][::-1]
                                                               for i in range(0, 16, 4)))
            out.append((proto, ip, int(port, 16), f[3]))
    return out


def _wait(pred, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return False


def test_zenoh_keys_rates_and_payloads():
    got = defaultdict(list)  # key -> [(wall time, payload)]
    lock = threading.Lock()

    def on_sample(s):
        with lock:
            got[str(s.key_expr)].append((time.monotonic(), json.loads(s.payload.to_string())))

    m = VehicleClient(api_port(INST), SYSID)
    with emulator(INST, speed="1", zenoh=True) as proc:
        session = None
        try:
            # the emulator may still be starting: retry the connection
            for _ in range(50):
                try:
                    session = _subscriber()
                    break
                except Exception:
                    time.sleep(0.1)
            assert session is not None, output(proc)
            session.declare_subscriber("sitl/**", on_sample)
            assert _wait(lambda: len(got[f"sitl/{SYSID}/pose"]) > 10, 10), output(proc)
            # nothing outside loopback: every socket of the emulator is bound to 127.0.0.1
            socks = _sockets_of(proc.pid)
            assert ("tcp", "127.0.0.1", 7447 + INST, "0A") in socks, socks  # 0A = LISTEN
            assert all(ip == "127.0.0.1" for _, ip, _, _ in socks), socks
            with lock:
                got.clear()
            pose_key = f"sitl/{SYSID}/pose"

            def sim_span() -> float:   # [s] of sim time the pose samples cover
                with lock:
                    ps = got.get(pose_key) or []
                    return ps[-1][1]["t"] - ps[0][1]["t"] if len(ps) > 1 else 0.0
            assert _wait(lambda: sim_span() >= 3.0, 15), output(proc)   # a 3 s window
            with lock:
                snap = {k: list(v) for k, v in got.items()}
            m.connect(timeout_real=5, home=False)
            # arm and fault motor 2: status, events and faults must follow
            m.send_command(400, 1)
            m.set_param("SIM_MOT2_LAMBDA", 0.5, mavlink.MAV_PARAM_TYPE_REAL32, wait=False)
            key = f"sitl/{SYSID}/"
            assert _wait(lambda: any(p["armed"] for _, p in got[key + "status"]), 5), output(proc)
            assert _wait(lambda: any(p["lam"][1] == 0.5 for _, p in got[key + "faults"]), 5)
            assert _wait(lambda: len(got[key + "events"]) > 0, 5)
        finally:
            if session is not None:
                session.close()
            m.close()

    key = f"sitl/{SYSID}/"
    assert {key + k for k in ("pose", "motors", "status")} <= set(snap), sorted(snap)
    for k, hz in (("pose", 50.0), ("motors", 50.0)):
        samples = snap[key + k]
        t_sim = [p["t"] for _, p in samples]
        assert all(b > a for a, b in zip(t_sim, t_sim[1:])), f"{k}: sim time not increasing"
        sim_rate = (len(t_sim) - 1) / (t_sim[-1] - t_sim[0])
        wall_rate = (len(samples) - 1) / (samples[-1][0] - samples[0][0])
        assert sim_rate == pytest.approx(hz, rel=0.01), (k, sim_rate)
        assert wall_rate == pytest.approx(hz, rel=0.1), (k, wall_rate)
    assert 2 <= len(snap[key + "status"]) <= 5  # 1 Hz over 3 s, nothing changing

    pose = snap[key + "pose"][-1][1]
    assert set(pose) >= {"t", "pos_ned", "v_ned", "lat", "lon", "alt", "q", "euler", "omega_frd"}
    assert len(pose["pos_ned"]) == 3 and len(pose["q"]) == 4 and len(pose["euler"]) == 3
    assert abs(sum(x * x for x in pose["q"]) - 1.0) < 1e-6
    assert 47.0 < pose["lat"] < 48.0 and 8.0 < pose["lon"] < 9.0  # the default home
    motors = snap[key + "motors"][-1][1]
    assert len(motors["f_cmd"]) == len(motors["f_actual"]) == len(motors["lam"]) == 4
    status = snap[key + "status"][-1][1]
    assert status["armed"] is False and status["landed_state"] == "ON_GROUND"
    assert isinstance(status["mode"], str)
    assert status["battery"] is not None and 0.0 <= status["battery"]["remaining"] <= 1.0

    fault = [p for _, p in got[key + "faults"] if p["lam"][1] == 0.5][0]
    assert fault["failed_motors"] == [2] and fault["lam"][0] == 1.0
    ev = got[key + "events"][0][1]
    assert set(ev) >= {"t", "severity", "kind", "text"} and ev["text"]
