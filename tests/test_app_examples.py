"""The README's client examples fly a real `sitl run`: tools/examples/mavsdk_fly.py (the
native mavsdk package) and tools/examples/pymavlink_takeoff.py. Instance 17."""
import subprocess
import sys

import yaml

from sitl.config import DEFAULT_CONFIG
from sitl.telemetry.flightlog import read_truth
from tests.emulator import REPO, emulator, output

INST = 17


def _config(tmp_path):
    # the default vehicle with a low RTL altitude, so the example's return is short
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    data.setdefault("params", {})["RTL_RETURN_ALT"] = 8.0
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


def _example(name, *args, timeout=120):
    return subprocess.run([sys.executable, str(REPO / "tools" / "examples" / name),
                           "--instance", str(INST), *args],
                          capture_output=True, text=True, timeout=timeout)


def test_mavsdk_example_flies_and_lands(tmp_path):
    logs = tmp_path / "logs"
    with emulator(INST, "--config", _config(tmp_path), speed="6", log_dir=str(logs)) as proc:
        p = _example("mavsdk_fly.py", "--alt", "4", "--dist", "15")
        assert p.returncode == 0, p.stdout + p.stderr[-3000:] + output(proc)
    assert "done" in p.stdout
    c = read_truth(next(logs.glob("*")) / f"sysid{1 + INST}.csv")
    assert max(c["n"]) > 14.0 and min(c["d"]) < -3.5       # it really went there
    assert c["armed"][-1] == 0 and abs(c["d"][-1]) < 0.2    # and came down


def test_pymavlink_example_takes_off_and_lands(tmp_path):
    with emulator(INST, "--config", _config(tmp_path), speed="6") as proc:
        p = _example("pymavlink_takeoff.py", "--alt", "3")
        assert p.returncode == 0, p.stdout + p.stderr[-3000:] + output(proc)
    assert "landed" in p.stdout
