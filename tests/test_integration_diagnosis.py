"""Motor diagnosis (issue 14) over MAVLink with the real emulator: a pymavlink ground
station (`sitl.client.VehicleClient`) reads lam_hat and sigma from NAMED_VALUE_FLOAT
(LAMi, LAMi_SD), sees the isolation STATUSTEXT after SIM_MOTn_LAMBDA is set in flight and
the recovery after it is cleared, and the FD_* ranges refused with the echo; the real
`mavsdk` package sees the STATUSTEXT."""
import asyncio
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.client import LinkError, VehicleClient
from tests.emulator import api_port, emulator, output

INSTANCE = 140
pytestmark = [pytest.mark.timeout(240), pytest.mark.slow]


class DiagClient(VehicleClient):
    """Keeps the newest NAMED_VALUE_FLOAT value of each name."""

    def on_message(self, tp, m):
        if tp == "NAMED_VALUE_FLOAT":
            name = m.name if isinstance(m.name, str) else m.name.decode()
            self.named = getattr(self, "named", {})
            self.named[name.rstrip("\x00")] = m.value


def _texts(c):
    return [t for _, _, t in c.texts]


def test_pymavlink_reads_lam_hat_and_the_isolation_statustext():
    with emulator(INSTANCE, speed="4") as proc:
        c = DiagClient(api_port(INSTANCE), 1 + INSTANCE)
        try:
            c.connect()
            c.wait(lambda: len(getattr(c, "named", {})) == 8, 3.0, "the 8 NAMED_VALUE_FLOATs")
            assert all(c.named[f"LAM{i}"] == 1.0 for i in (1, 2, 3, 4))   # held on the ground
            assert all(0.0 < c.named[f"LAM{i}_SD"] < 0.2 for i in (1, 2, 3, 4))
            # the 8 names at 10 Hz each: count over 2 s of sim time
            n0, t0 = len(c.log), c.t
            c.keep_log = True
            c.wait(lambda: c.t > t0 + 2.0, 5.0, "2 s")
            n = sum(1 for m in c.log[n0:] if m.get_type() == "NAMED_VALUE_FLOAT")
            assert 120 <= n <= 170, n
            # out of range: refused, the echo keeps the old value
            for name, bad in (("FD_LAM_THR", 1.5), ("FD_EST_Q", 0.0), ("FD_LAM_CONF", 20.0)):
                old = c.get_param(name)
                with pytest.raises(LinkError):
                    c.set_param(name, bad)
                assert c.get_param(name) == pytest.approx(old)
            # fly, degrade motor 2, see it flagged and estimated
            assert c.command(mav.MAV_CMD_NAV_TAKEOFF) == mav.MAV_RESULT_ACCEPTED
            c.arm()
            c.wait(lambda: c.landed_state == mav.MAV_LANDED_STATE_IN_AIR and
                   c.mode == "HOLD", 30.0, "takeoff then Hold")
            t_fault = c.t
            c.set_param("SIM_MOT2_LAMBDA", 0.6)
            c.wait(lambda: any(t.startswith("motor 2 degraded: lambda 0.")
                               for t in _texts(c)), 1.0, "the degraded STATUSTEXT")
            assert c.t - t_fault < 1.0
            c.wait(lambda: abs(c.named["LAM2"] - 0.6) < 0.05, 2.0, "LAM2 near 0.6")
            assert all(abs(c.named[f"LAM{i}"] - 1.0) < 0.05 for i in (1, 3, 4))
            assert not any(t.startswith(("motor 1 degraded", "motor 3 degraded",
                                         "motor 4 degraded")) for t in _texts(c))
            c.set_param("SIM_MOT2_LAMBDA", 1.0)
            c.wait(lambda: any(t.startswith("motor 2 healthy") for t in _texts(c)), 3.0,
                   "the healthy STATUSTEXT")
        except BaseException:
            print(output(proc))
            raise
        finally:
            c.close()


def test_mavsdk_sees_the_isolation_statustext():
    from mavsdk import ComponentType, Configuration
    from mavsdk.asyncio import Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    async def flight():
        m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        await m.__aenter__()
        await m.add_any_connection(f"udpin://0.0.0.0:{api_port(INSTANCE + 1)}")
        system = await m.first_autopilot(timeout_s=20)
        assert system is not None
        tel, action, param = TelemetryAsync(system), ActionAsync(system), ParamAsync(system)
        texts, state = [], {"t_us": 0, "alt": 0.0}

        async def follow_text():
            async for x in tel.subscribe_status_text():
                texts.append(x.text)

        async def follow_imu():
            async for x in tel.subscribe_imu():
                state["t_us"] = x.timestamp_us

        async def follow_pos():
            async for x in tel.subscribe_position():
                state["alt"] = x.relative_altitude_m
        tasks = [asyncio.ensure_future(f()) for f in (follow_text, follow_imu, follow_pos)]

        async def until(pred, sim_s, what):
            end, wall = None, time.monotonic() + 60
            while not pred():
                if state["t_us"]:
                    end = end or state["t_us"] + sim_s * 1e6
                    assert state["t_us"] < end, f"{what}: timeout; texts {texts[-5:]}"
                assert time.monotonic() < wall, f"{what}: wall timeout"
                await asyncio.sleep(0.02)
        try:
            await until(lambda: state["t_us"] > 0, 10, "telemetry")
            async for h in tel.subscribe_health_all_ok():
                if h:
                    break
            await action.arm()
            await action.takeoff()
            await until(lambda: state["alt"] > 2.0, 30, "takeoff")
            await param.set_param_float("SIM_MOT3_LAMBDA", 0.6)
            await until(lambda: any(t.startswith("motor 3 degraded: lambda 0.") for t in texts),
                        2.0, "degraded STATUSTEXT")
            await param.set_param_float("SIM_MOT3_LAMBDA", 1.0)
            await until(lambda: any(t.startswith("motor 3 healthy") for t in texts), 3.0,
                        "healthy STATUSTEXT")
        finally:
            for t in tasks:
                t.cancel()
            await m.__aexit__(None, None, None)

    with emulator(INSTANCE + 1, speed="2") as proc:
        try:
            asyncio.run(asyncio.wait_for(flight(), 200))
        except BaseException:
            print(output(proc))
            raise


def test_zenoh_diagnosis_key_at_10_hz():
    import json
    import threading

    import zenoh

    inst = INSTANCE + 2
    got, lock = [], threading.Lock()

    def on_sample(s):
        with lock:
            got.append(json.loads(s.payload.to_string()))

    def subscriber():
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{7447 + inst}"]')
        conf.insert_json5("listen/endpoints", "[]")
        conf.insert_json5("scouting/multicast/enabled", "false")
        return zenoh.open(conf)

    with emulator(inst, speed="2", zenoh=True) as proc:
        session = None
        try:
            for _ in range(50):
                try:
                    session = subscriber()
                    break
                except Exception:
                    time.sleep(0.1)
            assert session is not None, output(proc)
            session.declare_subscriber(f"sitl/{1 + inst}/diagnosis", on_sample)
            wall = time.monotonic() + 30
            while time.monotonic() < wall:
                with lock:
                    if len(got) >= 20:
                        break
                time.sleep(0.05)
            with lock:
                samples = list(got)
            assert len(samples) >= 20, output(proc)
            p = samples[-1]
            assert set(p) == {"t", "lam_hat", "sigma", "degraded", "held"}
            assert p["lam_hat"] == [1.0] * 4 and p["held"] is True
            assert p["degraded"] == [False] * 4 and all(0 < s < 0.2 for s in p["sigma"])
            t = [x["t"] for x in samples]
            rate = (len(t) - 1) / (t[-1] - t[0])
            assert rate == pytest.approx(10.0, rel=0.05)
        finally:
            if session is not None:
                session.close()
