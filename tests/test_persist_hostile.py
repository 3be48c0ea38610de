"""Saved state against hostile or unlucky use, with the real emulator (issue 15, defects
10, 7, 4, 9). Instances 153-156.

10  PARAM_SET 11, 12, 13.5 in a burst, kill -9 right after the last echo: the file and
    the restarted vehicle hold 13.5 (the echo waits for the save).
"""
import json
import os
import signal

import pytest

from pymavlink.dialects.v20 import common as mav
from tests.hostile import run_emulator, stderr_of
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(120)


def test_echo_means_saved_even_after_kill9(tmp_path):
    inst = 153
    state = tmp_path / "state"
    for rnd in range(3):
        with run_emulator(inst, tmp_path, "--state-dir", str(state), "--no-log",
                          speed="1") as proc:
            c = Client(inst)
            try:
                c.connect()
                if rnd:
                    assert c.get_param("GF_MAX_HOR_DIST") == 13.5 + rnd - 1, stderr_of(proc)
                vals = (11.0, 12.0, 13.5 + rnd)
                for v in vals:   # a burst: no wait between them
                    c.conn.mav.param_set_send(c.sysid, 1, b"GF_MAX_HOR_DIST", v,
                                              mav.MAV_PARAM_TYPE_REAL32)
                c.wait(lambda: c.params.get("GF_MAX_HOR_DIST") == vals[-1], 5.0,
                       "the last echo")
                os.kill(proc.pid, signal.SIGKILL)   # right after the echo
                proc.wait(10)
            finally:
                c.close()
        saved = json.loads((state / f"instance-{inst}" / "params.json").read_text())
        assert saved["params"]["GF_MAX_HOR_DIST"] == vals[-1]
