"""Lockstep scenarios replay bit for bit: a scenario with client-timed steps (`at`, `after`,
`on` an event, a scheduled fault) run by `sitl test`'s runner against the real emulator in
--lockstep, twice at --speed max and once at --speed 1, writes byte-identical truth CSVs,
and the scheduled fault comes at its sim time exactly (instances 174-176)."""
import re

import pytest

from sitl.scenario.runner import run_scenario
from sitl.scenario.schema import load_scenario

SCENARIO = """
name: lockstep-replay
timeout: 40
timeline:
  - arm: true
  - takeoff: 4
  - wait: {event: takeoff_complete, timeout: 20}
  - after: 0.5
    goto: {n: 2, e: -1, alt: 5}
  - at: 9.5
    param: {MPC_XY_VEL_MAX: 3.0}
  - at: 12
schedule:
  - at: 8
    lambda: {1: 0.8}
  - on: {altitude_above: 4.5}
    lambda: {2: 0.9}
expect:
  no_crash: true
"""
FAULT_AT = 8.0   # [s sim from the scenario start]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("lockstep")
    path = root / "lockstep_replay.yaml"
    path.write_text(SCENARIO)
    sc = load_scenario(path)
    out = {}
    for key, speed, inst in (("max1", "max", 174), ("max2", "max", 175), ("rt", "1", 176)):
        res = run_scenario(sc, speed=speed, out_dir=root / key, pool=(inst,), plot=False)
        assert res.error is None, (key, res.error)
        logs = root / key / "logs"
        csv = next(p for p in logs.rglob("sysid*.csv") if not p.name.endswith("-events.csv"))
        out[key] = (res, csv.read_bytes(), csv.with_name(csv.stem + "-events.csv").read_text())
    return out


@pytest.mark.slow
def test_truth_csv_is_byte_identical_twice(runs):
    (_, a, _), (_, b, _) = runs["max1"], runs["max2"]
    assert len(a) > 100_000          # a real flight's log, not an empty file
    assert a == b


@pytest.mark.slow
def test_truth_csv_is_byte_identical_at_two_speeds(runs):
    (_, a, _), (_, c, _) = runs["max1"], runs["rt"]
    assert a == c


@pytest.mark.slow
def test_fault_onset_is_at_its_scheduled_sim_time(runs):
    for key, (res, _, events) in runs.items():
        t0 = res.record.start_t
        onsets = [float(t) for t, text in re.findall(r"^([\d.]+),WARNING,fault,(motor 1 [^\n]*)$",
                                                     events, re.M)]
        assert onsets, (key, events)
        # the fault is set at the grant that ends at t0 + 8 s: the model applies it on
        # the next step, which the event log stamps with the step's start time
        assert onsets[0] == pytest.approx(t0 + FAULT_AT, abs=1e-9), (key, t0, onsets)
