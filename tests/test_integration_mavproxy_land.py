"""MAVProxy's `land` (MAV_CMD_DO_LAND_START to component 0) with real MAVProxy piped as a
user would: `wp load` a mission with a DO_LAND_START landing sequence, arm, start it, say
`land` on the way out; the vehicle skips to the landing sequence and lands on its point.
Judged on the emulator's events and truth logs. Needs MAVProxy (not in the extras: skipped
without it, as the README's MAVProxy recipe test). Instance 109."""
import math
import subprocess

import pytest

from sitl.model.frames import Home
from sitl.telemetry.flightlog import read_truth
from tests.emulator import api_port, emulator, output

INST = 109
HOME = Home(47.397742, 8.545594, 488.0)
pytestmark = [pytest.mark.timeout(240), pytest.mark.slow]


def _wpl(path):
    """QGC WPL 110: takeoff, out 60 m, across, DO_LAND_START, (10, 10), land there."""
    rows = [(3, 22, 0, 0, 10), (3, 16, 60, 0, 10), (3, 16, 60, 60, 10), (2, 189, None, None, 0),
            (3, 16, 10, 10, 10), (3, 21, 10, 10, 0)]
    lines = ["QGC WPL 110"]
    for seq, (frame, cmd, n, e, z) in enumerate(rows):
        lat, lon = (0.0, 0.0) if n is None else HOME.ned_to_lla(n, e, 0.0)[:2]
        lines.append(f"{seq}\t0\t{frame}\t{cmd}\t0\t0\t0\t0\t{lat:.8f}\t{lon:.8f}\t{z}\t1")
    path.write_text("\n".join(lines) + "\n")


def _events(logs):
    (f,) = logs.rglob("*-events.csv")
    return [ln.split(",", 3) for ln in f.read_text().splitlines()[1:]]


def test_mavproxy_land_jumps_to_the_landing_sequence(tmp_path):
    mavproxy = subprocess.run(["bash", "-c", "command -v mavproxy.py"],
                              capture_output=True, text=True).stdout.strip()
    if not mavproxy:
        pytest.skip("MAVProxy is not installed (pip install MAVProxy)")
    _wpl(tmp_path / "landstart.txt")
    recipe = ('(sleep 6; echo "wp load landstart.txt"; sleep 4; echo "arm throttle"; sleep 2; '
              'echo "long MISSION_START"; sleep 14; echo "land"; sleep 30; echo exit) | '
              f'mavproxy.py --master=udpin:127.0.0.1:{api_port(INST)}')
    logs = tmp_path / "logs"
    with emulator(INST, speed="1", log_dir=str(logs)) as proc:
        p = subprocess.run(["bash", "-c", recipe], cwd=tmp_path, capture_output=True,
                           text=True, timeout=150, stdin=subprocess.DEVNULL)
        assert p.returncode in (0, 1), p.stdout[-3000:] + p.stderr[-3000:] + output(proc)
    assert "DO_LAND_START: ACCEPTED" in p.stdout, p.stdout[-3000:]
    ev = _events(logs)
    reached = [int(e[3].split()[2]) for e in ev if e[2] == "mission_item_reached"]
    kinds = [e[2] for e in ev]
    assert 2 not in reached and reached[-2:] == [4, 5], reached     # skipped to the sequence
    assert "landed" in kinds and kinds[-1] in ("disarm", "mode"), kinds
    (csv,) = logs.rglob("sysid*[0-9].csv")
    tr = read_truth(csv)
    n, e = tr["n"][-1], tr["e"][-1]
    print(f"MAVProxy land: items reached {reached}, landed at ({n:.2f}, {e:.2f}) m "
          "(landing point (10, 10))")
    assert math.hypot(n - 10, e - 10) < 1.0 and tr["on_ground"][-1] == 1
