"""`sitl run` as a user starts it: first heartbeat within 2 s of launch, SIGTERM/SIGINT stop
within 1 s with logs flushed and ports freed, COMMAND_ACK latency at speed 1, several
vehicles in one process. Instances 11-14."""
import signal
import socket
import statistics
import struct
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from sitl.model.frames import Home
from tests.emulator import REPO, api_port, emulator, output, vehicle_api_port


def _listen(instance):
    return mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port(instance)}",
                                      source_system=245, source_component=190)


def _wait_msg(m, type_, timeout, cond=lambda msg: True):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        msg = m.recv_match(type=type_, blocking=True, timeout=0.2)
        if msg is not None and cond(msg):
            return msg
    return None


def _drain(m):
    """Drop every datagram queued on the connection's socket."""
    m.port.setblocking(False)
    try:
        while m.port.recv(65536):
            pass
    except BlockingIOError:
        pass


def _port_free(port):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_heartbeat_within_2s_and_clean_stop(tmp_path, sig):
    inst = 11
    m = _listen(inst)
    try:
        t0 = time.monotonic()
        with emulator(inst, speed="1", log_dir=str(tmp_path)) as proc:
            hb = _wait_msg(m, "HEARTBEAT", 10, lambda h: h.get_srcSystem() == 1 + inst)
            t_hb = time.monotonic() - t0
            assert hb is not None, output(proc)
            assert t_hb < 2.0, f"first heartbeat {t_hb:.2f} s after launch"
            assert not _port_free(vehicle_api_port(inst))
            _wait_msg(m, "SYSTEM_TIME", 5, lambda s: s.time_boot_ms >= 1500)
            t1 = time.monotonic()
            proc.send_signal(sig)
            rc = proc.wait(5)
            t_stop = time.monotonic() - t1
        assert rc == 0, output(proc)
        assert t_stop < 1.0, f"stopped {t_stop:.2f} s after the signal"
        assert _port_free(vehicle_api_port(inst)) and _port_free(18570 + inst)
        runs = list(tmp_path.glob("*-i11"))
        assert len(runs) == 1
        rows = (runs[0] / "sysid12.csv").read_text().splitlines()
        last_t = float(rows[-1].split(",")[0])
        assert last_t >= 1.4, "CSV not flushed up to the stop"
        assert (runs[0] / "sysid12.tlog").stat().st_size > 1000
    finally:
        m.close()


def test_boot_heartbeat_first_and_what_a_client_sends_meanwhile_is_answered():
    """The first frames are the boot SYS_STATUS and HEARTBEAT (MAV_STATE_UNINIT, sequence 0
    and 1), sent once the ports are bound and before the vehicle is built; the node's
    frames go on at sequence 2 (no loss counted); a request sent on seeing the boot
    HEARTBEAT waits in the bound socket and is answered; then the HEARTBEAT says STANDBY
    with PX4's mode."""
    inst = 11
    m = _listen(inst)
    try:
        with emulator(inst, speed="1") as proc:
            st = _wait_msg(m, None, 10)
            assert st is not None, output(proc)
            assert (st.get_type(), st.get_seq()) == ("SYS_STATUS", 0), st
            hb = _wait_msg(m, None, 10)
            assert (hb.get_type(), hb.system_status, hb.get_seq(), hb.autopilot) == \
                ("HEARTBEAT", 0, 1, 12), hb
            m.mav.command_long_send(1 + inst, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
            autopilot = lambda msg: msg.get_srcComponent() == 1  # noqa: E731 (not the camera)
            nxt = _wait_msg(m, None, 10, autopilot)
            assert nxt is not None and nxt.get_seq() == 2, nxt
            assert _wait_msg(m, "AUTOPILOT_VERSION", 5) is not None, output(proc)
            hb = _wait_msg(m, "HEARTBEAT", 5, autopilot)
            assert hb.system_status == 3 and hb.base_mode & 1 and hb.custom_mode, hb
    finally:
        m.close()


def test_a_late_listener_first_hears_the_autopilot_not_the_camera():
    """A pymavlink script started against a running vehicle (listening on the API link's
    port once the vehicle is up): its wait_heartbeat() returns the autopilot's HEARTBEAT,
    so target_system and flightmode are the vehicle's, although the camera's HEARTBEAT
    goes just before the autopilot's every second."""
    inst = 11
    watch = mavutil.mavlink_connection(f"udpout:127.0.0.1:{vehicle_api_port(inst)}",
                                       source_system=246, source_component=190)
    try:
        with emulator(inst, speed="1") as proc:
            seen = None
            end = time.monotonic() + 20
            while seen is None and time.monotonic() < end:   # a heard peer: first contact
                watch.mav.heartbeat_send(6, 8, 0, 0, 0)
                seen = _wait_msg(watch, "SYSTEM_TIME", 0.5, lambda st: st.time_boot_ms > 1500)
            assert seen is not None, output(proc)
            for _ in range(3):
                m = _listen(inst)
                try:
                    hb = m.wait_heartbeat(timeout=5)
                    assert hb is not None, output(proc)
                    assert (hb.get_srcComponent(), hb.autopilot) == (1, 12), hb
                    assert (m.target_system, m.flightmode) == (1 + inst, "LOITER")
                finally:
                    m.close()
                _wait_msg(watch, "SYSTEM_TIME", 3, lambda st: st.time_boot_ms > seen.time_boot_ms)
                seen = watch.messages.get("SYSTEM_TIME", seen)
    finally:
        watch.close()


SO_TIMESTAMP = getattr(socket, "SO_TIMESTAMP", 29)  # Linux value; Python may not export it


def _ack_round_trips(m, sysid, n):
    """Send ``n`` MAV_CMD_REQUEST_MESSAGE(AUTOPILOT_VERSION) and time each COMMAND_ACK: from
    just before the send to the ACK's arrival in our socket (the kernel's receive timestamp,
    so this test process's own wake-up delays do not count; the emulator's do). Datagrams
    are matched on their MAVLink 2 header (msgid 77 in bytes 7-9) rather than parsed."""
    sock = m.port
    sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMP, 1)
    lat = []
    for _ in range(n):
        _drain(m)
        sock.settimeout(1.0)
        t = time.time()
        m.mav.command_long_send(sysid, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
        while True:
            data, anc, _, _ = sock.recvmsg(65536, socket.CMSG_SPACE(16))
            if data[:1] == b"\xfd" and data[7:10] == b"\x4d\x00\x00":
                t_rx = time.time()
                for level, kind, raw in anc:
                    if level == socket.SOL_SOCKET and kind == SO_TIMESTAMP:
                        sec, usec = struct.unpack("qq", raw[:16])
                        t_rx = sec + usec * 1e-6
                lat.append(t_rx - t)
                break
        time.sleep(0.01)
    return sorted(lat)


def test_command_ack_latency_at_speed_1():
    # p99 < 5 ms, in at least one of six windows of 200 commands: a window can be spoilt
    # by another process hogging both cores of a small CI machine, or by the VM's host
    # (seen: three spoilt windows in a row during a full suite run), but an emulator that
    # answers late (e.g. only between chunks of a busy tick) fails all of them. The figure
    # itself is measured by tools/ack_latency.py.
    inst = 12
    m = _listen(inst)
    try:
        with emulator(inst, speed="1") as proc:
            up = lambda h: h.get_srcComponent() == 1 and h.system_status != 0  # noqa: E731
            assert _wait_msg(m, "HEARTBEAT", 10, up) is not None, output(proc)  # not boot's
            p99s = []
            for _ in range(6):
                lat = _ack_round_trips(m, 1 + inst, 200)
                p50, p99 = statistics.median(lat), lat[int(0.99 * len(lat)) - 1]
                p99s.append(p99)
                print(f"COMMAND_ACK round trip: p50 {p50 * 1e3:.2f} ms, p99 {p99 * 1e3:.2f} ms")
                if p99 < 0.005:
                    break
            assert min(p99s) < 0.005, [f"{x * 1e3:.2f} ms" for x in p99s]
    finally:
        m.close()


def test_several_vehicles_in_one_process():
    first, count = 13, 3
    conns = [_listen(first + k) for k in range(count)]
    try:
        with emulator(first, "--count", str(count), speed="2") as proc:
            pos = []
            for k, m in enumerate(conns):
                hb = _wait_msg(m, "HEARTBEAT", 10)
                assert hb is not None, output(proc)
                assert hb.get_srcSystem() == 1 + first + k  # sysid = 1 + instance
                lp = _wait_msg(m, "LOCAL_POSITION_NED", 5)
                gp = _wait_msg(m, "GLOBAL_POSITION_INT", 5)
                assert lp is not None and gp is not None
                pos.append((gp.lat, gp.lon))
            # a few metres apart, not on top of each other
            for a in range(count):
                for b in range(a + 1, count):
                    n, e, _ = Home(pos[a][0] * 1e-7, pos[a][1] * 1e-7, 0.0).lla_to_ned(
                        pos[b][0] * 1e-7, pos[b][1] * 1e-7, 0.0)
                    assert 1.0 < (n ** 2 + e ** 2) ** 0.5 < 50.0, pos
    finally:
        for m in conns:
            m.close()


def test_port_in_use_is_one_line_exit_1(tmp_path):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", vehicle_api_port(14)))
    try:
        p = subprocess.run([sys.executable, "-m", "sitl", "run", "--instance", "14",
                            "--no-zenoh", "--log-dir", str(tmp_path), "--state-dir",
                            str(tmp_path)], cwd=REPO,
                           capture_output=True, text=True, timeout=30)
    finally:
        s.close()
    assert p.returncode == 1
    err = [ln for ln in p.stderr.splitlines() if "error" in ln]
    assert len(err) == 1 and ("in use" in err[0] or "Errno" in err[0]), p.stderr


def test_no_zenoh_means_zenoh_is_never_imported(tmp_path):
    # campaigns start many processes: --no-zenoh must not pay for importing zenoh
    code = ("import sys; from sitl.cli import main; "
            "rc = main(['run', '--instance', '11', '--speed', 'max', '--duration', '0.5', "
            f"'--no-zenoh', '--log-dir', {str(tmp_path)!r}, '--state-dir', {str(tmp_path)!r}]); "
            "print('zenoh' in sys.modules, rc)")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                       timeout=60)
    assert p.stdout.split() == ["False", "0"], p.stdout + p.stderr


def test_traffic_does_not_starve_the_tick():
    # a client hammering the endpoint (heartbeats, pings, message requests: ~1500 frames/s)
    # must not slow sim time down at speed 1, and commands are still answered
    inst = 14
    m = _listen(inst)
    try:
        with emulator(inst, speed="1") as proc:
            assert _wait_msg(m, "HEARTBEAT", 10) is not None, output(proc)
            _drain(m)
            first = _wait_msg(m, "SYSTEM_TIME", 5)
            w0, s0 = time.monotonic(), first.time_boot_ms / 1e3
            end = w0 + 3.0
            sent = 0
            while time.monotonic() < end:
                for _ in range(5):
                    m.mav.heartbeat_send(6, 8, 0, 0, 4)
                    m.mav.ping_send(int(time.time() * 1e6), sent, 0, 0)
                    m.mav.command_long_send(1 + inst, 1, 512, 0, 30, 0, 0, 0, 0, 0, 0)
                    sent += 3
                time.sleep(0.01)
            _drain(m)  # what queued up meanwhile is stale: take the next fresh SYSTEM_TIME
            last = _wait_msg(m, "SYSTEM_TIME", 5)
            assert last is not None, output(proc)
            w1, s1 = time.monotonic(), last.time_boot_ms / 1e3
            ratio = (s1 - s0) / (w1 - w0)
            assert sent > 3000
            # 0.95: one ~100 ms stall of a busy CI machine at either end is not starvation
            assert ratio > 0.95, f"sim/wall {ratio:.3f} under {sent} frames"
            assert proc.poll() is None
    finally:
        m.close()
