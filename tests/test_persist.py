"""Saved parameters: round trip, persist=False, corrupt files set aside, SIGKILL safety."""
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sitl import paramdefs
from sitl.params import ParamStore
from sitl.persist import ParamPersist, params_path, read_saved, wipe

REPO = Path(__file__).resolve().parent.parent


def store():
    return ParamStore(paramdefs.ALL)


def test_round_trip_and_only_user_changes(tmp_path):
    path = params_path(3, tmp_path)
    assert path == tmp_path / "instance-3" / "params.json"
    s = store()
    pp = ParamPersist(s, path)
    assert pp.load() == {}
    assert not pp.flush()  # nothing changed: no file
    assert not path.exists()
    assert s.set("GF_MAX_HOR_DIST", 120.0) is None
    assert s.set("NAV_DLL_ACT", 2) is None
    assert s.set("SIM_MOT2_LAMBDA", 0.5) is None  # a fault parameter: never saved
    assert pp.flush() and pp.writes == 1
    doc = json.loads(path.read_text())
    assert doc == {"format": 1, "params": {"GF_MAX_HOR_DIST": 120.0, "NAV_DLL_ACT": 2}}
    s2 = store()
    lines = []
    applied = ParamPersist(s2, path, warn=lines.append).load()
    assert applied == {"GF_MAX_HOR_DIST": 120.0, "NAV_DLL_ACT": 2}
    assert s2["GF_MAX_HOR_DIST"] == 120.0 and s2["NAV_DLL_ACT"] == 2
    assert s2["SIM_MOT2_LAMBDA"] == 1.0
    assert lines == []


def test_value_set_back_to_default_is_still_a_user_choice(tmp_path):
    path = tmp_path / "p.json"
    s = store()
    pp = ParamPersist(s, path)
    pp.load()
    s.set("GF_ACTION", 3)
    s.set("GF_ACTION", 2)  # the default, but chosen by the user over a config value
    pp.flush()
    assert json.loads(path.read_text())["params"] == {"GF_ACTION": 2}


def test_burst_costs_one_write(tmp_path):
    s = store()
    pp = ParamPersist(s, tmp_path / "p.json")
    pp.load()
    for i in range(100):
        s.set("GF_MAX_HOR_DIST", float(i + 1))
    assert pp.flush() and not pp.flush()
    assert pp.writes == 1


def test_writes_rate_limited_but_close_writes_at_once(tmp_path):
    s = store()
    pp = ParamPersist(s, tmp_path / "p.json")
    pp.min_interval_s = 60.0  # (a slow machine must not make the second flush due)
    pp.load()
    s.set("GF_ACTION", 3)
    assert pp.flush()
    s.set("GF_ACTION", 4)
    assert not pp.flush()  # within min_interval_s of the last write: later
    assert pp.dirty
    assert pp.close()
    assert json.loads((tmp_path / "p.json").read_text())["params"] == {"GF_ACTION": 4}


def test_corrupt_file_set_aside_one_line_defaults(tmp_path):
    path = tmp_path / "instance-0" / "params.json"
    path.parent.mkdir()
    path.write_bytes(b'{"format": 1, "params": {"GF_MAX_H')
    lines = []
    s = store()
    assert ParamPersist(s, path, warn=lines.append).load() == {}
    assert len(lines) == 1 and "unreadable" in lines[0] and "defaults" in lines[0]
    assert not path.exists()
    aside = list(path.parent.glob("params.json.corrupt-*"))
    assert len(aside) == 1 and aside[0].read_bytes().startswith(b'{"format"')
    assert s["GF_MAX_HOR_DIST"] == 0.0
    # a second corrupt file does not overwrite the first one kept aside
    path.write_bytes(b"\xff\xfe garbage")
    assert read_saved(path, lines.append) == {}
    assert len(list(path.parent.glob("params.json.corrupt-*"))) == 2


def test_wrong_shape_set_aside(tmp_path):
    path = tmp_path / "p.json"
    for bad in ("[1, 2]", '{"format": 99, "params": {}}', '{"format": 1, "params": []}'):
        path.write_text(bad)
        lines = []
        assert read_saved(path, lines.append) == {}
        assert len(lines) == 1 and not path.exists()


def test_unknown_and_invalid_entries_skipped_in_one_line(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"format": 1, "params": {
        "GF_MAX_HOR_DIST": 50.0, "NO_SUCH_PARAM": 1, "NAV_DLL_ACT": 4,
        "SIM_MOT1_LAMBDA": 0.0}}))
    lines = []
    s = store()
    assert ParamPersist(s, path, warn=lines.append).load() == {"GF_MAX_HOR_DIST": 50.0}
    assert len(lines) == 1
    for name in ("NO_SUCH_PARAM", "NAV_DLL_ACT", "SIM_MOT1_LAMBDA"):
        assert name in lines[0]
    assert s["SIM_MOT1_LAMBDA"] == 1.0 and s["NAV_DLL_ACT"] == 0


def test_stale_tmp_removed_and_wipe(tmp_path):
    path = params_path(5, tmp_path)
    path.parent.mkdir(parents=True)
    stale = path.with_name(".params.json.tmp-99999")
    stale.write_text("half")
    s = store()
    pp = ParamPersist(s, path)
    pp.load()
    assert not stale.exists()
    s.set("GF_ACTION", 5)
    pp.flush()
    assert wipe(5, tmp_path) and not path.exists()
    assert not wipe(5, tmp_path)
    s2 = store()
    ParamPersist(s2, path).load()
    assert s2["GF_ACTION"] == 2


def test_unwritable_dir_reported_once_vehicle_unaffected(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    s = store()
    lines = []
    pp = ParamPersist(s, blocker / "sub" / "p.json", warn=lines.append)
    pp.load()
    s.set("GF_ACTION", 3)
    assert not pp.flush()
    s.set("GF_ACTION", 4)
    assert not pp.flush(force=True)
    assert len([x for x in lines if "cannot save" in x]) == 1
    assert s["GF_ACTION"] == 4


_WRITER = textwrap.dedent("""
    import sys
    from sitl import paramdefs
    from sitl.params import ParamStore
    from sitl.persist import ParamPersist
    names = sys.argv[2].split(",")
    s = ParamStore(paramdefs.ALL)
    pp = ParamPersist(s, sys.argv[1])
    pp.min_interval_s = 0.0  # every generation written (and acknowledged) at once
    pp.load()
    gen = int(s[names[0]])
    while True:
        gen += 1
        for n in names:
            assert s.set(n, float(gen)) is None
        pp.flush()
        sys.stdout.write(f"{gen}\\n")
        sys.stdout.flush()
""")


def test_sigkill_during_write_burst_never_corrupts(tmp_path):
    """A child saves generation after generation (every name set to the generation number,
    one atomic write each) and reports each finished write; we SIGKILL it at random moments.
    The file must always parse and hold one whole generation: the last reported one or the
    one being written when the kill came."""
    path = tmp_path / "instance-0" / "params.json"
    names = ["GF_MAX_HOR_DIST", "BAT1_CAPACITY", "SYS_AUTOSTART"]  # ranges >= 10000
    rng = random.Random(7)
    previous = 0
    for _ in range(12):
        child = subprocess.Popen([sys.executable, "-c", _WRITER, str(path), ",".join(names)],
                                 cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        first = child.stdout.readline()  # at least one write done: the burst is running
        assert first, child.stderr.read().decode()
        time.sleep(rng.uniform(0.0, 0.05))
        os.kill(child.pid, signal.SIGKILL)
        rest = child.stdout.read()
        child.wait()
        acked = [int(x) for x in (first + rest).split()]
        lines = []
        saved = read_saved(path, lines.append)
        assert lines == [], lines  # never corrupt
        gens = {saved[n] for n in names}
        assert len(gens) == 1, saved  # one whole generation
        g = int(gens.pop())
        assert g in (acked[-1], acked[-1] + 1), (g, acked[-1])
        assert g > previous
        previous = g
    assert previous < 10000


def test_prepare_puts_saved_values_into_a_config_copy(tmp_path):
    from sitl.config import validate
    from sitl.persist import prepare
    cfg = validate({"params": {"GF_ACTION": 3}}, "t.yaml")
    s = store()
    pp = ParamPersist(s, params_path(7, tmp_path))
    pp.load()
    s.set("GF_ACTION", 5)
    s.set("SIM_MOT1_LAMBDA", 0.1)
    pp.flush()
    lines = []
    vcfg, saved, path = prepare(cfg, 7, tmp_path, warn=lines.append)
    assert saved == {"GF_ACTION": 5} and path == params_path(7, tmp_path)
    assert vcfg.params["GF_ACTION"] == 5 and vcfg.params["SIM_MOT1_LAMBDA"] == 1.0
    assert cfg.params["GF_ACTION"] == 3  # the shared config is untouched
    assert lines == []
    vcfg, saved, _ = prepare(cfg, 7, tmp_path, wipe_params=True, warn=lines.append)
    assert saved == {} and vcfg.params["GF_ACTION"] == 3
    assert len(lines) == 1 and "wiped" in lines[0]
    assert not path.exists()


def test_loaded_line_names_count_path_and_what_differs(tmp_path):
    from sitl.config import validate
    from sitl.persist import SHOWN, loaded_line
    cfg = validate({"params": {"GF_ACTION": 3}}, "t.yaml")
    path = params_path(0, tmp_path)
    line = loaded_line(0, path, {"GF_ACTION": 3}, cfg)
    assert "loaded 1 saved parameter from" in line and str(path) in line
    assert "all equal to the config's values" in line and "--wipe-params" in line
    names = [p.name for p in paramdefs.MAVLINK if p.persist and p.kind == "float"
             and p.section is None][:SHOWN + 2]
    saved = {n: cfg.params[n] + 1.5 for n in names}
    line = loaded_line(0, path, saved, cfg)
    assert f"loaded {SHOWN + 2} saved parameters" in line and "and 2 more" in line
    assert sum(f"{n}=" in line for n in names) == SHOWN
    assert len(line.splitlines()) == 1


@pytest.mark.parametrize("saved", [{}, {"CTL_FTC_MODE": 2}])
def test_app_says_at_start_what_it_loaded(tmp_path, saved):
    import io

    from sitl.app import App
    from sitl.clock import make_clock
    from sitl.config import load_config
    if saved:
        pp = ParamPersist(store(), params_path(3, tmp_path))
        pp.mark("CTL_FTC_MODE", 2)
        assert pp.close()
    out = io.StringIO()
    app = App(load_config(), make_clock(None), instance=3, mavlink=False, out=out,
              state_dir=tmp_path)
    try:
        lines = out.getvalue().splitlines()
        if not saved:
            assert lines == []  # nothing saved: nothing said
        else:
            assert len(lines) == 1 and "loaded 1 saved parameter" in lines[0], lines
            assert "CTL_FTC_MODE=2" in lines[0] and str(params_path(3, tmp_path)) in lines[0]
            assert "--wipe-params" in lines[0]
            assert app.slots[0].vehicle.params["CTL_FTC_MODE"] == 2
    finally:
        app.close()
