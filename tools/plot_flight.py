#!/usr/bin/env python3
"""Plot a run's ground-truth log: position, attitude, motor thrusts and lambda vs sim time.

    python tools/plot_flight.py logs/20260101-120000-i0          # every vehicle in the run
    python tools/plot_flight.py logs/                            # the newest run in logs/
    python tools/plot_flight.py RUN_DIR --out plots/ --sysid 1
    python tools/plot_flight.py logs/<run>/sysid1-1.ulg          # one flight's ULog

Reads ``RUN_DIR/sysid<N>.csv`` (written by ``sitl run``), or a ``.ulg`` (its
``sitl_truth``, ``vehicle_status`` and ``vehicle_global_position`` topics; needs pyulog:
``pip install -e '.[ulog]'``) and writes ``<name>-position.png``, ``-attitude.png``,
``-motors.png`` and ``-lambda.png`` beside it (or in --out). Needs matplotlib:
``pip install -e '.[plot]'``.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sitl.scenario.plotting import mode_colors, mode_spans, unwrap_deg  # noqa: E402
from sitl.telemetry.flightlog import read_truth  # noqa: E402


class NoRun(Exception):
    """The path names no run (one line for the user)."""


def _truth_csvs(folder: Path, pattern: str) -> list[Path]:
    return sorted(p for p in folder.glob(pattern) if not p.stem.endswith("-events"))


def find_run(path: Path, pattern: str = "sysid*.csv") -> tuple[Path, list[Path]]:
    """The run folder and its truth CSVs: ``path`` itself if it holds them, else the
    newest run folder inside it (the log dir, e.g. ``logs/``: newest by the time its truth
    CSVs were last written). Raises `NoRun` saying why not."""
    if not path.exists():
        raise NoRun(f"{path} does not exist (give a run folder such as logs/<run>, or logs/)")
    if path.is_file() and path.match(pattern) and not path.stem.endswith("-events"):
        return path.parent, [path]
    if not path.is_dir():
        raise NoRun(f"{path} is not a folder (give a run folder such as logs/<run>, or logs/)")
    csvs = _truth_csvs(path, pattern)
    if csvs:
        return path, csvs
    runs = [(max(p.stat().st_mtime for p in c), d.name, d, c) for d in path.iterdir()
            if d.is_dir() and (c := _truth_csvs(d, pattern))]
    if not runs:
        raise NoRun(f"no run in {path}: no {pattern} in it or in a folder inside it")
    _, _, run, csvs = max(runs, key=lambda r: r[:2])
    return run, csvs


def _mode_bands(ax, spans, colors) -> None:
    """Shade each mode's stretch of time (named once, in the figure's mode legend)."""
    for t0, t1, m in spans:
        ax.axvspan(t0, t1, color=colors[m], alpha=0.35, lw=0, zorder=0)


def read_ulog(path: Path) -> dict[str, list]:
    """A ULog's ground truth in the truth CSV's columns (at sitl_truth's rate): position,
    velocity, attitude (from the quaternion), body rates, thrusts, lambda, the mode (from
    vehicle_status.nav_state) and the altitude (vehicle_global_position)."""
    import numpy as np
    from pyulog import ULog

    from sitl.telemetry.ulog_topics import NAV_STATE
    u = ULog(str(path), ["sitl_truth", "vehicle_status", "vehicle_global_position"])
    tr = u.get_dataset("sitl_truth").data
    t = tr["timestamp"]
    c: dict[str, list] = {"t_s": list(t * 1e-6)}
    for k, col in enumerate(("n", "e", "d")):
        c[col] = list(tr[f"pos_ned[{k}]"])
    for k, col in enumerate(("vn", "ve", "vd")):
        c[col] = list(tr[f"v_ned[{k}]"])
    for k, col in enumerate(("p", "q", "r")):
        c[col] = list(tr[f"omega_frd[{k}]"])
    qw, qx, qy, qz = (tr[f"q_frd_ned[{k}]"].astype(float) for k in range(4))
    c["roll"] = list(np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy)))
    c["pitch"] = list(np.arcsin(np.clip(2 * (qw * qy - qz * qx), -1, 1)))
    c["yaw"] = list(np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))
    for i in (1, 2, 3, 4):
        c[f"f_cmd{i}"] = list(tr[f"f_cmd[{i - 1}]"])
        c[f"f_act{i}"] = list(tr[f"f_actual[{i - 1}]"])
        c[f"lam{i}"] = list(tr[f"lambda[{i - 1}]"])
    names = {nav: m.name for m, nav in NAV_STATE.items()}
    st = u.get_dataset("vehicle_status").data
    idx = np.clip(np.searchsorted(st["timestamp"], t, side="right") - 1, 0, None)
    c["mode"] = [names.get(int(st["nav_state"][i]), "OTHER") for i in idx]
    gp = u.get_dataset("vehicle_global_position").data
    c["alt"] = list(np.interp(t, gp["timestamp"], gp["alt"]))
    return c


def plot_vehicle(path: Path, out_dir: Path, plt) -> list[Path]:
    from matplotlib.patches import Patch
    c = read_ulog(path) if path.suffix == ".ulg" else read_truth(path)
    t = c["t_s"]
    stem = path.stem
    spans = mode_spans(t, c["mode"])
    colors = mode_colors(spans)
    mode_handles = [Patch(facecolor=col, alpha=0.6, label=m) for m, col in colors.items()]
    written = []

    def fig(name, rows, title):
        f, axes = plt.subplots(len(rows), 1, sharex=True, figsize=(10, 0.9 + 2.1 * len(rows)),
                               squeeze=False, layout="constrained")
        for ax, (ylabel, series) in zip(axes[:, 0], rows):
            _mode_bands(ax, spans, colors)
            for label, ys in series:
                ax.plot(t, ys, lw=1.1, label=label)
            ax.set_ylabel(ylabel)
            ax.grid(True, lw=0.3)
            # outside the plot, right: never over the data or the mode legend
            ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8,
                      borderaxespad=0.0)
        axes[-1, 0].set_xlabel("sim time [s]")
        axes[0, 0].set_xlim(t[0], t[-1])
        f.suptitle(f"{stem}: {title}")
        f.legend(handles=mode_handles, loc="outside lower center", ncol=min(len(colors), 8),
                 fontsize=8, title="flight mode (shaded)", title_fontsize=8, frameon=False)
        p = out_dir / f"{stem}-{name}.png"
        f.savefig(p, dpi=110)
        plt.close(f)
        written.append(p)

    deg = 180.0 / math.pi
    fig("position", [
        ("position NED [m]", [("north", c["n"]), ("east", c["e"]), ("down", c["d"])]),
        ("velocity NED [m/s]", [("vn", c["vn"]), ("ve", c["ve"]), ("vd", c["vd"])]),
        ("altitude AMSL [m]", [("alt", c["alt"])]),
    ], "position")
    fig("attitude", [
        ("roll, pitch [deg]", [(k, [x * deg for x in c[k]]) for k in ("roll", "pitch")]),
        ("yaw [deg]\n(unwrapped)", [("yaw", unwrap_deg(c["yaw"]))]),
        ("body rates FRD [deg/s]", [(k, [x * deg for x in c[k]]) for k in ("p", "q", "r")]),
    ], "attitude")
    fig("motors", [
        (f"motor {i} [N]", [("commanded", c[f"f_cmd{i}"]), ("actual", c[f"f_act{i}"])])
        for i in (1, 2, 3, 4)
    ], "thrust per motor")
    fig("lambda", [
        ("lambda [1]", [(f"lambda{i}", c[f"lam{i}"]) for i in (1, 2, 3, 4)]),
    ], "motor effectiveness")
    return written


def _error(msg: str) -> int:
    print(f"plot_flight: error: {msg}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Plot a sitl run's ground-truth logs (CSV or ULog).")
    ap.add_argument("run_dir", metavar="RUN_DIR",
                    help="a run folder under the log dir, the log dir (its newest run), or "
                         "a .ulg file")
    ap.add_argument("--out", metavar="DIR", default=None, help="write PNGs here (default RUN_DIR)")
    ap.add_argument("--sysid", type=int, default=None, help="only this vehicle")
    a = ap.parse_args(argv)
    pattern = f"sysid{a.sysid}.csv" if a.sysid is not None else "sysid*.csv"
    given = Path(a.run_dir)
    try:
        if given.suffix == ".ulg" and given.is_file():
            run, csvs = given.parent, [given]
        else:
            run, csvs = find_run(given, pattern)
    except NoRun as e:
        return _error(str(e))
    if run != Path(a.run_dir):
        print(f"plotting the newest run in {a.run_dir}: {run}")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return _error("matplotlib is not installed (pip install -e '.[plot]')")
    out = Path(a.out) if a.out else run
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return _error(f"--out {out}: {e.strerror}")
    for p in csvs:
        try:
            written = plot_vehicle(p, out, plt)
        except ImportError as e:
            return _error(f"{p}: reading a ULog needs pyulog (pip install -e '.[ulog]'): {e}")
        except Exception as e:  # truncated or foreign CSV / ULog (pyulog raises its own)
            return _error(f"{p}: not a complete truth log ({type(e).__name__}: {e})")
        for w in written:
            print(w)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
