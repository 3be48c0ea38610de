"""The README's client examples fly a real `sitl run`: tools/examples/mavsdk_fly.py (the
native mavsdk package) and tools/examples/pymavlink_takeoff.py. Instance 17; the real-time
run as the README shows it: instance 60."""
import subprocess
import sys

import pytest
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


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_mavsdk_example_as_the_readme_runs_it(tmp_path):
    """`sitl run &` then `python tools/examples/mavsdk_fly.py`, as the README shows it: the
    default config (RTL climbs to RTL_RETURN_ALT, 60 m), real time, Zenoh on, the script's
    own defaults; only the instance differs, so a running emulator is not disturbed
    (about 85 s of wall time)."""
    logs = tmp_path / "logs"
    with emulator(60, speed="1", zenoh=True, log_dir=str(logs)) as proc:
        p = subprocess.run([sys.executable, "tools/examples/mavsdk_fly.py", "--instance", "60"],
                           cwd=REPO, capture_output=True, text=True, timeout=280)
        assert p.returncode == 0, p.stdout + p.stderr[-3000:] + output(proc)
    assert "done" in p.stdout
    c = read_truth(next(logs.glob("*")) / "sysid61.csv")
    assert max(c["n"]) > 19.0 and min(c["d"]) < -59.0      # the goto, then RTL at 60 m
    assert c["armed"][-1] == 0 and abs(c["d"][-1]) < 0.2
