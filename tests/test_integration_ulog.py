"""ULog, log download and the MAVLink shell against the real emulator process, with the
real `mavsdk` package (LogFiles, Shell) and pymavlink. Instances 120-126 (ports of 125
and 126 for the pymavlink side links)."""
import asyncio
import os
import threading
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.log_files import LogFilesAsync  # noqa: E402
from mavsdk.asyncio.plugins.shell import ShellAsync  # noqa: E402
from mavsdk.plugins.log_files import LogFilesError, LogFilesResult  # noqa: E402
from mavsdk.plugins.shell import Device  # noqa: E402
from pyulog import ULog  # noqa: E402

from sitl.client import VehicleClient
from tests.emulator import api_port, emulator, output
from tests.test_integration_mavsdk import Watch, connect

pytestmark = pytest.mark.timeout(300)
SIDE_PORT = {120: api_port(125), 122: api_port(126)}   # pymavlink's own link per emulator


def side_config(tmp: Path, inst: int) -> str:
    """No GCS link (port 14550 is everyone's), and an extra link to pymavlink's port."""
    p = tmp / f"cfg{inst}.yaml"
    p.write_text("mavlink:\n  gcs: false\n  links:\n"
                 f"    - {{mode: out, host: 127.0.0.1, port: {SIDE_PORT[inst]}}}\n"
                 "params:\n  NAV_DLL_ACT: 0\n")
    return str(p)


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 280))


async def fly_and_land(system, w: Watch):
    action = ActionAsync(system)
    await w.until(lambda: w.t_us > 0 and "position" in w.v, 10, "telemetry")
    await action.set_takeoff_altitude(4.0)
    await action.arm()
    await action.takeoff()
    await w.until(lambda: w.v["in_air"] and w.rel_alt() > 3.0, 30, "takeoff")
    await action.land()
    await w.until(lambda: not w.v["armed"], 60, "landed and disarmed")


async def shell_lines(shell: ShellAsync, received: list, command: str, done) -> str:
    n0 = len(received)
    await shell.send(command, Device.SHELL)
    t_end = time.monotonic() + 10
    while time.monotonic() < t_end:
        text = "".join(received[n0:])
        if done(text):
            return text
        await asyncio.sleep(0.05)
    raise AssertionError(f"shell: no answer to {command!r}: {''.join(received[n0:])!r}")


@pytest.fixture(scope="module")
def one(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ul120")
    logs = tmp / "logs"
    with emulator(120, "--config", side_config(tmp, 120), speed="10", log_dir=str(logs)) as p:
        yield p, logs, tmp


def test_mavsdk_logfiles_and_shell(one):
    proc, logs, tmp = one

    async def main():
        m, system = await connect(120)
        w = Watch(system)
        w.start()
        try:
            lf, shell = LogFilesAsync(system), ShellAsync(system)
            with pytest.raises(LogFilesError) as e:
                await lf.get_entries()
            assert e.value.result == LogFilesResult.NO_LOGFILES
            await fly_and_land(system, w)
            entries = await lf.get_entries()
            files = sorted(logs.glob("*/sysid121-*.ulg"))
            assert len(entries) == 1 and len(files) == 1, (entries, files)
            assert entries[0].size_bytes == files[0].stat().st_size
            out = tmp / "down.ulg"
            last = None
            async for result, progress in lf.download_log_file(entries[0], str(out)):
                last = result
            assert last == LogFilesResult.SUCCESS
            assert out.read_bytes() == files[0].read_bytes()
            u = ULog(str(out))
            assert "vehicle_local_position" in {d.name for d in u.data_list}
            assert any(m.message == "Armed" for m in u.logged_messages)
            # the shell
            received: list[str] = []

            async def follow():
                async for r in shell.subscribe_receive():
                    received.append(r.data)
            task = asyncio.ensure_future(follow())
            await asyncio.sleep(0.2)
            text = await shell_lines(shell, received, "ver all",
                                     lambda t: "PX4 git-hash" in t and t.endswith("nsh> "))
            assert "HW arch: PX4_SITL" in text
            text = await shell_lines(shell, received, "listener vehicle_status",
                                     lambda t: t.endswith("nsh> "))
            assert "nav_state:" in text
            text = await shell_lines(shell, received, "nope", lambda t: t.endswith("nsh> "))
            assert "nsh: nope: command not found" in text
            text = await shell_lines(shell, received, "param set MIS_TAKEOFF_ALT 6",
                                     lambda t: t.endswith("nsh> "))
            assert "-> new: 6.0000" in text
            text = await shell_lines(shell, received, "sitl", lambda t: t.endswith("nsh> "))
            assert "10x real time" in text and "lambda" in text
            task.cancel()
            # erase
            await lf.erase_all_log_files()
            await asyncio.sleep(0.3)
            assert not list(logs.glob("*/sysid121-*.ulg"))
            with pytest.raises(LogFilesError):
                await lf.get_entries()
        finally:
            w.stop()
            await m.__aexit__(None, None, None)
    run(main())
    assert proc.poll() is None, output(proc)


def test_pymavlink_log_requests(one):
    """PX4's answers to requests a GCS gets wrong, on pymavlink's own link."""
    proc, logs, _tmp = one
    c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{SIDE_PORT[120]}", source_system=254)
    try:
        hb = c.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
        assert hb is not None, output(proc)
        c.target_system = 121
        # a fresh log to ask for (the MAVSDK test erased the others)
        c.mav.command_long_send(121, 1, 22, 0, 0, 0, 0, 0, 0, 0, 3.0)
        c.mav.command_long_send(121, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        t_end = time.monotonic() + 20
        while not list(logs.glob("*/sysid121-*.ulg")) and time.monotonic() < t_end:
            c.recv_match(blocking=True, timeout=0.2)
        c.mav.log_request_list_send(121, 1, 0, 0xFFFF)
        e = c.recv_match(type="LOG_ENTRY", blocking=True, timeout=5)
        assert e is not None and e.num_logs >= 1 and e.id == e.last_log_num == e.num_logs - 1
        c.mav.log_request_data_send(121, 1, 99, 0, 90)            # no such log: no answer
        assert c.recv_match(type="LOG_DATA", blocking=True, timeout=1.0) is None
        c.mav.log_request_data_send(121, 1, 0, 0, 180)
        got = [c.recv_match(type="LOG_DATA", blocking=True, timeout=5) for _ in range(2)]
        assert [(d.ofs, d.count) for d in got] == [(0, 90), (90, 90)]
        assert bytes(got[0].data[:7]) == b"ULog\x01\x12\x35"
        c.mav.log_request_data_send(121, 1, 0, 1 << 30, 90)       # past the end: count 0
        d = c.recv_match(type="LOG_DATA", blocking=True, timeout=5)
        assert d is not None and d.ofs == 1 << 30 and d.count == 0
        c.mav.log_request_end_send(121, 1)
        c.mav.command_long_send(121, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0)   # force disarm
    finally:
        c.close()
    assert proc.poll() is None, output(proc)


@pytest.mark.slow
def test_download_throughput_while_flying_real_time(tmp_path):
    """A long log of an earlier run, downloaded with MAVSDK while the vehicle flies in real
    time: byte-identical, >= 1 MB/s and no heartbeat gap on the side link (these two are
    not judged when the emulator reports that the CPU cannot keep it in real time, or the
    load average exceeds the cores)."""
    logs = tmp_path / "logs"
    # run 1: a hover at --speed max makes a log of ~36 kB per sim second from arming to the
    # end; the client arms after its own connect, tens of sim seconds in at ~20x (more on a
    # loaded machine): 240 s leave a log over 2 MB however late it arms
    cl = VehicleClient(api_port(121), 122)
    with emulator(121, "--duration", "240", speed="max", log_dir=str(logs)) as p1:
        cl.connect(timeout_real=20, home=False)
        nan = float("nan")
        cl.send_command(22, 0, 0, 0, nan, nan, nan, 5.0)
        cl.send_command(400, 1)
        cl.close()
        assert p1.wait(180) == 0, output(p1)
    # the second run is sysid 123: rename run 1's log so that it is this vehicle's
    (first,) = logs.glob("*/sysid122-1.ulg")
    big = first.with_name("sysid123-1.ulg")
    first.rename(big)
    size = big.stat().st_size
    assert size > 2_000_000, size
    beats: list[float] = []
    stop = threading.Event()

    def listen():
        c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{SIDE_PORT[122]}")
        while not stop.is_set():
            m = c.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if m is not None and m.get_srcSystem() == 123:
                beats.append(time.monotonic())
        c.close()
    th = threading.Thread(target=listen, daemon=True)
    with emulator(122, "--config", side_config(tmp_path, 122), speed="1",
                  log_dir=str(logs)) as p2:
        th.start()

        async def main():
            m, system = await connect(122)
            w = Watch(system)
            w.start()
            try:
                action, lf = ActionAsync(system), LogFilesAsync(system)
                await w.until(lambda: w.t_us > 0 and "position" in w.v, 10, "telemetry")
                await action.arm()
                await action.takeoff()
                await w.until(lambda: w.v["in_air"] and w.rel_alt() > 1.5, 30, "takeoff")
                w.stop()     # the client's own telemetry callbacks would compete for the CPU
                entries = await lf.get_entries()
                assert entries[0].size_bytes == size and len(entries) == 2
                out = tmp_path / "down.ulg"
                t0 = time.monotonic()
                async for _r, _p in lf.download_log_file(entries[0], str(out)):
                    pass
                dt = time.monotonic() - t0
                assert await w.tel.in_air()                  # flew all along
                # the emulator's own figure: MB/s while a request was open (its side of the
                # chunk-by-chunk round trips), from the shell's `top`
                sh = ShellAsync(system)
                got: list[str] = []

                async def follow():
                    async for r in sh.subscribe_receive():
                        got.append(r.data)
                task = asyncio.ensure_future(follow())
                await asyncio.sleep(0.2)
                top = await shell_lines(sh, got, "top", lambda t: t.endswith("nsh> "))
                task.cancel()
                served = [x for x in top.splitlines() if x.startswith("log download:")]
                return out, dt, t0, served
            finally:
                w.stop()
                await m.__aexit__(None, None, None)
        out, dt, t0, served = run(main())
        stop.set()
        th.join(5)
        assert p2.poll() is None, output(p2)
        lag = [x for x in output(p2).splitlines() if "behind" in x][-1:]
    assert out.read_bytes() == big.read_bytes()
    ULog(str(out))
    rate = size / dt
    during = [b for b in beats if t0 - 1.5 <= b <= t0 + dt + 1.5]
    gaps = [b - a for a, b in zip(during, during[1:])]
    before = [b for b in beats if b < t0 - 1.5]
    gaps0 = [b - a for a, b in zip(before, before[1:])]
    print(f"\ndownload: {size} B in {dt:.2f} s = {rate / 1e6:.2f} MB/s; "
          f"heartbeats during it: {len(during)}, worst gap {max(gaps, default=0):.2f} s "
          f"(before it: {max(gaps0, default=0):.2f} s); {served}; {lag}")
    load = os.getloadavg()[0]
    if lag or load > (os.cpu_count() or 1):
        # the emulator said it could not keep real time, or more runnable processes than
        # cores: chunk-by-chunk round trips then wait for the scheduler, not the link
        pytest.skip(f"machine overloaded (load {load:.1f} on {os.cpu_count()} cores; "
                    f"{lag}): {rate / 1e6:.2f} MB/s, worst heartbeat gap "
                    f"{max(gaps, default=0):.2f} s not judged")
    assert rate >= 1e6, rate
    assert len(during) >= int(dt) and max(gaps) < 1.5, gaps
