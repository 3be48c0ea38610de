"""What goes into the plots (matplotlib Agg, no emulator): campaign heat maps colour the
survivors on their own scale and mark crash cells apart, outcomes get one colour each;
the scenario PNG and tools/plot_flight.py draw yaw unwrapped and labels that do not
overlap; plot_flight.py finds the newest run in a log dir and refuses a bad path in one
line with exit code 2."""
import importlib.util
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap, to_hex  # noqa: E402

from sitl.scenario.expect import Metrics, RunRecord, Trace  # noqa: E402
from sitl.scenario.plotting import (OUTCOME_CODE, OUTCOME_COLORS, heat_grid,  # noqa: E402
                                    label_lanes, mode_spans, unwrap_deg)
from sitl.scenario.report import heatmap, heatmap_figure, plot_run  # noqa: E402
from sitl.scenario.runner import ScenarioResult  # noqa: E402
from sitl.telemetry.flightlog import COLUMNS  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
TOOL = REPO / "tools" / "plot_flight.py"
PNG = b"\x89PNG\r\n\x1a\n"


def _plot_flight():
    spec = importlib.util.spec_from_file_location("plot_flight", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# --- campaign heat maps ---------------------------------------------------------------
def _rows():
    """motors x lambda; lambda 0 crashes (max_alt_err 10 m, as a crash leaves it), one
    error run, one failed expectation; survivors 0.004 .. 0.41 m (the issue's numbers)."""
    rows = []
    for m in ("1", "2"):
        for lam, e in (("0", 10.0), ("0.5", 0.41), ("0.8", 0.05), ("1", 0.004)):
            crash = lam == "0"
            out = "crash" if crash else "pass"
            rows.append({"motors": m, "lambda": lam, "outcome": out, "crashed": int(crash),
                         "max_alt_err": str(e)})
    rows.append({"motors": "3", "lambda": "0.5", "outcome": "error", "crashed": "0",
                 "max_alt_err": ""})
    rows.append({"motors": "3", "lambda": "1", "outcome": "fail", "crashed": "0",
                 "max_alt_err": "0.2"})
    # a cell where one run survived and one crashed (another sweep axis): a crash cell
    rows.append({"motors": "3", "lambda": "0.8", "outcome": "pass", "crashed": "0",
                 "max_alt_err": "0.3"})
    rows.append({"motors": "3", "lambda": "0.8", "outcome": "crash", "crashed": "1",
                 "max_alt_err": "9.0"})
    for r in rows:
        r["outcome_code"] = OUTCOME_CODE[r["outcome"]]
    return rows


def test_heat_grid_scale_from_survivors_only():
    g = heat_grid(_rows(), "lambda", "motors", "max_alt_err")
    assert g.xs == ["0", "0.5", "0.8", "1"] and g.ys == ["1", "2", "3"]
    assert g.limits() == (0.004, 0.41)       # not pinned by the crash cells' 10 m / 9 m
    for i in range(2):
        assert g.marks[i][0] == "crash" and math.isnan(g.grid[i][0])
        assert g.grid[i][1] == pytest.approx(0.41)
    assert g.marks[2] == ["", "error", "crash", ""]   # mixed cell: crash wins
    assert math.isnan(g.grid[2][2]) and math.isnan(g.grid[2][1])
    assert g.grid[2][3] == pytest.approx(0.2) and g.failed[2][3]
    assert g.counts == {"pass": 7, "fail": 1, "error": 1, "crash": 3}


def test_heatmap_figure_colours_survivors_and_marks_crashes(tmp_path):
    g = heat_grid(_rows(), "lambda", "motors", "max_alt_err")
    fig = heatmap_figure(g, "c: max_alt_err", "m")
    ax = fig.axes[0]
    im = ax.images[0]
    assert (im.norm.vmin, im.norm.vmax) == (0.004, 0.41)
    data = im.get_array()
    assert data.mask[0][0] and data.mask[1][0] and data.mask[2][2]   # crash: off the scale
    assert not data.mask[0][1]
    texts = [t.get_text() for t in ax.texts]
    assert texts.count("CRASH") == 3 and texts.count("ERR") == 1 and "0.2*" in texts
    hatched = [p for p in ax.patches if p.get_hatch()]
    assert len(hatched) == 4
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("crash (3 runs") for t in legend), legend
    assert any(t.startswith("error (1 run)") for t in legend), legend
    assert len(fig.axes) == 2   # the plot and its colour bar
    fig.savefig(tmp_path / "h.png")
    plt.close(fig)


def test_outcome_heatmap_is_categorical():
    g = heat_grid(_rows(), "lambda", "motors", "outcome_code")
    assert g.categorical and not any(m for row in g.marks for m in row)
    assert g.grid[0] == [3.0, 0.0, 0.0, 0.0]     # worst outcome code per cell
    assert math.isnan(g.grid[2][0]) and g.grid[2][1:] == [2.0, 3.0, 1.0]
    fig = heatmap_figure(g, "c: outcome", "0 pass 1 fail 2 error 3 crash")
    ax = fig.axes[0]
    im = ax.images[0]
    assert isinstance(im.cmap, ListedColormap) and im.cmap.N == len(OUTCOME_CODE)
    assert [to_hex(c) for c in im.cmap.colors] == [OUTCOME_COLORS[o] for o in OUTCOME_CODE]
    assert isinstance(im.norm, BoundaryNorm)
    # each code maps to its own colour, exactly
    for o, code in OUTCOME_CODE.items():
        assert to_hex(im.cmap(im.norm(code))) == OUTCOME_COLORS[o]
    assert len(fig.axes) == 1   # a legend, no continuous colour bar
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert [t.split()[0] for t in legend] == list(OUTCOME_CODE)
    assert "crash (3 runs)" in legend and "fail (1 run)" in legend
    plt.close(fig)


def test_heatmap_writes_png(tmp_path):
    for value in ("max_alt_err", "outcome_code"):
        p = tmp_path / f"{value}.png"
        assert heatmap(_rows(), "lambda", "motors", value, p, f"demo: {value}", "m")
        assert p.read_bytes()[:8] == PNG
    assert not heatmap([], "lambda", "motors", "max_alt_err", tmp_path / "x.png", "t")


# --- angles, modes, labels ------------------------------------------------------------
def _spinning_yaw(n=400):
    """Yaw [rad] wrapped to (-pi, pi], turning 2.5 times one way, then back."""
    out = []
    for k in range(n):
        a = 5 * math.pi * (k / (n / 2) if k < n / 2 else (n - k) / (n / 2))
        out.append(math.atan2(math.sin(a), math.cos(a)))
    return out


def _max_jump(ys):
    return max(abs(b - a) for a, b in zip(ys, ys[1:]))


def test_unwrap_deg_removes_the_wrap():
    yaw = _spinning_yaw()
    assert _max_jump([math.degrees(y) for y in yaw]) > 300   # the raw series jumps
    u = unwrap_deg(yaw)
    assert _max_jump(u) < 10
    assert max(u) - min(u) == pytest.approx(900, abs=10)      # 2.5 turns, kept
    for y, d in zip(yaw, u):   # same angle, whole turns apart
        assert (d - math.degrees(y)) / 360 == pytest.approx(round((d - math.degrees(y)) / 360))
    assert unwrap_deg([]) == []


def test_mode_spans_and_lanes():
    t = [0, 1, 2, 3, 4, 5]
    assert mode_spans(t, ["HOLD", "HOLD", "TAKEOFF", "HOLD", "HOLD", "LAND"]) == [
        (0, 2, "HOLD"), (2, 3, "TAKEOFF"), (3, 5, "HOLD"), (5, 5, "LAND")]
    # three long labels close together need three lanes; a later one reuses lane 0
    assert label_lanes([0, 1, 2, 20], [5, 5, 5, 5]) == [0, 1, 2, 0]
    assert label_lanes([0, 6, 12], [5, 5, 5]) == [0, 0, 0]


def _result(n=600, dt=0.1):
    yaw = _spinning_yaw(n)
    tr = Trace(source="synthetic", t=[k * dt for k in range(n)], n=[0.0] * n, e=[0.0] * n,
               d=[-min(5.0, k * dt) for k in range(n)], vd=[0.0] * n, roll=[0.0] * n,
               pitch=[0.0] * n, yaw=yaw, on_ground=[False] * n)
    rec = RunRecord(name="synthetic")
    # a burst of actions within one second: their labels would stack on each other
    rec.actions = [(1.0, "s0", "arm", ""), (1.1, "s1", "takeoff", "8 m"),
                   (1.2, "s2", "lambda", "motors 1 to 0.7"), (1.3, "s3", "goto", "20 m north"),
                   (1.4, "s4", "wait", "2 s"), (30.0, "s5", "land", "")]
    return ScenarioResult(name="synthetic", path="x.yaml", passed=True, metrics=Metrics(),
                          record=rec, trace=tr)


def _overlap(a, b) -> bool:
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def test_scenario_plot_unwraps_heading_and_stacks_labels(tmp_path, monkeypatch):
    figs = []
    monkeypatch.setattr(plt, "close", figs.append)   # keep the figure to look into it
    p = tmp_path / "synthetic.png"
    plot_run(_result(), p)
    assert p.read_bytes()[:8] == PNG
    fig = figs[0]
    heading = next(a for a in fig.axes if a.get_ylabel().startswith("heading"))
    ys = heading.lines[0].get_ydata()
    assert _max_jump(ys) < 180 and max(ys) - min(ys) > 720
    strip = next(a for a in fig.axes if a.get_title(loc="left").startswith("actions"))
    texts = [t for t in strip.texts if t.get_text().strip()]
    assert [t.get_text().strip() for t in texts] == [
        "arm", "takeoff 8 m", "lambda motors 1 to 0.7", "goto 20 m north", "land"]
    r = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(r) for t in texts]
    for i in range(len(boxes)):
        for j in range(i):
            assert not _overlap(boxes[i], boxes[j]), (texts[i].get_text(), texts[j].get_text())
    monkeypatch.undo()
    plt.close(fig)


# --- tools/plot_flight.py -------------------------------------------------------------
def _write_truth(path: Path, n=500, dt=0.05):
    """A truth CSV with every column: yaw spinning through +/-180 deg, modes changing
    quickly (labels drawn at each change would overlap)."""
    yaw = _spinning_yaw(n)
    modes = ["HOLD"] * 20 + ["TAKEOFF"] * 5 + ["HOLD"] * 3 + ["POSCTL"] * 2 + ["MISSION"] * 3
    modes += ["RTL"] * 4 + ["LAND"] * (n - len(modes))
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        f.write(",".join(COLUMNS) + "\n")
        for k in range(n):
            row = {c: 0.0 for c in COLUMNS}
            row.update(t_s=k * dt, mode=modes[k], armed=1, landed_state=2, yaw=yaw[k],
                       qw=1.0, lam1=1.0, lam2=1.0, lam3=1.0, lam4=1.0, alt=488.0)
            f.write(",".join(str(row[c]) for c in COLUMNS) + "\n")


def test_plot_flight_data_yaw_unwrapped_modes_in_one_legend(tmp_path):
    pf = _plot_flight()
    csv = tmp_path / "run" / "sysid1.csv"
    _write_truth(csv)
    figs = []

    class Plt:   # pyplot, but keep every figure to look into it
        def __getattr__(self, name):
            return getattr(plt, name)

        @staticmethod
        def close(f):
            figs.append(f)

    written = pf.plot_vehicle(csv, tmp_path, Plt())
    assert [p.name for p in written] == [f"sysid1-{k}.png" for k in
                                         ("position", "attitude", "motors", "lambda")]
    for p in written:
        assert p.read_bytes()[:8] == PNG
    att = figs[1]
    yaw_ax = next(a for a in att.axes if a.get_ylabel().startswith("yaw"))
    ys = yaw_ax.lines[0].get_ydata()
    assert _max_jump(ys) < 180 and max(ys) - min(ys) > 720
    for f in figs:
        # mode names only in the one figure legend (no text labels on the axes),
        # each mode once, series legends outside the axes on the right
        assert all(not a.texts for a in f.axes)
        (leg,) = f.legends
        assert [t.get_text() for t in leg.get_texts()] == [
            "HOLD", "TAKEOFF", "POSCTL", "MISSION", "RTL", "LAND"]
        r = f.canvas.get_renderer()
        for a in f.axes:
            box = a.get_legend().get_window_extent(r)
            assert box.x0 >= a.get_window_extent(r).x1
            assert not _overlap(box, leg.get_window_extent(r))
        plt.close(f)


def test_plot_flight_picks_the_newest_run_in_a_log_dir(tmp_path):
    pf = _plot_flight()
    logs = tmp_path / "logs"
    old, new = logs / "20260101-120000-i0" / "sysid1.csv", logs / "20251231-090000-i3" / "sysid4.csv"
    _write_truth(old, n=50)
    _write_truth(new, n=50)
    (logs / "notes").mkdir()
    os.utime(old, (1_000_000, 1_000_000))     # by write time, not by the name
    assert pf.find_run(logs) == (new.parent, [new])
    assert pf.find_run(old.parent) == (old.parent, [old])
    assert pf.find_run(old) == (old.parent, [old])
    out = tmp_path / "png"
    p = subprocess.run([sys.executable, str(TOOL), str(logs), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert f"newest run in {logs}: {new.parent}" in p.stdout
    assert sorted(x.name for x in out.iterdir()) == sorted(
        f"sysid4-{k}.png" for k in ("attitude", "lambda", "motors", "position"))


@pytest.mark.parametrize("case", ["missing", "empty", "file", "sysid"])
def test_plot_flight_bad_path_one_line_exit_2(tmp_path, case):
    (tmp_path / "logs" / "run").mkdir(parents=True)
    arg = {"missing": [str(tmp_path / "nope")], "empty": [str(tmp_path / "logs")],
           "file": [str(tmp_path / "f.txt")], "sysid": [str(tmp_path / "logs"), "--sysid", "7"]}
    (tmp_path / "f.txt").write_text("x")
    if case == "sysid":
        _write_truth(tmp_path / "logs" / "run" / "sysid1.csv", n=20)
    p = subprocess.run([sys.executable, str(TOOL), *arg[case]], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("plot_flight: error: "), p.stderr
    want = {"missing": "nope does not exist", "empty": "no run in", "file": "is not a folder",
            "sysid": "no sysid7.csv"}[case]
    assert want in lines[0] and "Traceback" not in p.stderr
    assert p.stdout == ""
