"""Saved parameters with the real emulator: survive a restart, --wipe-params, fault params
start at 1.0, a corrupt file is set aside, and SIGKILL during a burst of PARAM_SETs never
leaves a corrupt file. Instances 33-34."""
import json
import os
import signal
import time

import pytest

from tests.emulator import emulator, output
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(180)


def session(instance, state_dir, *args):
    """(context manager, client) for one emulator run."""
    return emulator(instance, "--state-dir", str(state_dir), *args)


def test_params_survive_restart_and_wipe(tmp_path):
    state = tmp_path / "state"
    with session(33, state) as proc:
        c = Client(33)
        try:
            c.connect()
            c.set_param("GF_MAX_HOR_DIST", 123.0)
            c.set_param("NAV_DLL_ACT", 3)
            c.set_param("SIM_MOT2_LAMBDA", 0.25)
            c.sleep(0.5)
        finally:
            c.close()
    saved = json.loads((state / "instance-33" / "params.json").read_text())["params"]
    assert saved == {"GF_MAX_HOR_DIST": 123.0, "NAV_DLL_ACT": 3}
    with session(33, state) as proc:
        c = Client(33)
        try:
            c.connect()
            assert c.get_param("GF_MAX_HOR_DIST") == 123.0
            assert c.get_param("NAV_DLL_ACT") == 3
            assert c.get_param("SIM_MOT2_LAMBDA") == 1.0  # faults never persist
        finally:
            c.close()
    with session(33, state, "--wipe-params") as proc:
        c = Client(33)
        try:
            c.connect()
            assert c.get_param("GF_MAX_HOR_DIST") == 0.0
            assert c.get_param("NAV_DLL_ACT") == 0
        finally:
            c.close()
        assert "wiped" in output(proc) or "defaults" in output(proc)


def test_corrupt_file_kept_aside_start_on_defaults(tmp_path):
    state = tmp_path / "state"
    d = state / "instance-33"
    d.mkdir(parents=True)
    (d / "params.json").write_text('{"format": 1, "params": {"GF_MAX_HOR')
    with session(33, state) as proc:
        c = Client(33)
        try:
            c.connect()
            assert c.get_param("GF_MAX_HOR_DIST") == 0.0
        finally:
            c.close()
        err = output(proc)
    lines = [x for x in err.splitlines() if "unreadable" in x]
    assert len(lines) == 1, err
    assert list(d.glob("params.json.corrupt-*"))


def test_sigkill_during_param_burst(tmp_path):
    """PARAM_SET bursts (generation g: every name set to g), SIGKILL at a random moment,
    restart: the file parses (no 'unreadable' line) and every value is one that was sent
    (or the default); every value echoed before the kill is there (an echo goes out only
    once the value is saved)."""
    state = tmp_path / "state"
    names = ["GF_MAX_HOR_DIST", "BAT1_CAPACITY"]  # the float params with ranges >= 10000
    rng_delays = [0.3, 0.55, 0.8, 1.1]
    sent: set[float] = set()
    checked = 0  # rounds in which some generation was echoed before the kill
    for k, delay in enumerate(rng_delays):
        cm = session(34, state)
        proc = cm.__enter__()
        c = Client(34)
        echoed: list[tuple[float, int]] = []  # (wall time, generation fully echoed)
        try:
            c.connect()
            t_kill = time.monotonic() + delay
            g = 2000 * k + 1  # a round stays below the next round's numbers (and 10000)
            while time.monotonic() < t_kill and g < 2000 * (k + 1) - 1:
                g += 1
                sent.add(float(g))  # sent, maybe applied, even if the kill beats the echo
                for n in names:
                    c.conn.mav.param_set_send(c.sysid, 1, n.encode(), float(g), 9)
                c.wait(lambda: all(c.params.get(n) == g for n in names), 5.0, f"echo {g}")
                echoed.append((time.monotonic(), g))
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(5)
        finally:
            c.close()
            cm.__exit__(None, None, None)
        settled = [gen for _wt, gen in echoed]
        with session(34, state) as proc2:
            c = Client(34)
            try:
                c.connect()
                values = {n: c.get_param(n) for n in names}
            finally:
                c.close()
            err = output(proc2)
        assert "unreadable" not in err, err
        for n in names:
            v = values[n]
            assert v in sent, (n, v)
            if settled:
                assert v >= settled[-1], (n, v, settled[-1])
        checked += bool(settled)
    assert checked >= 2  # the strong check ran (the kills came mid-burst, late enough)
