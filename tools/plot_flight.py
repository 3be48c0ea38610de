#!/usr/bin/env python3
"""Plot a run's ground-truth log: position, attitude, motor thrusts and lambda vs sim time.

    python tools/plot_flight.py logs/20260101-120000-i0          # every vehicle in the run
    python tools/plot_flight.py RUN_DIR --out plots/ --sysid 1

Reads ``RUN_DIR/sysid<N>.csv`` (written by ``sitl run``) and writes
``sysid<N>-position.png``, ``-attitude.png``, ``-motors.png`` and ``-lambda.png`` into
RUN_DIR (or --out). Needs matplotlib: ``pip install -e '.[plot]'``.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sitl.telemetry.flightlog import read_truth  # noqa: E402


def _mode_changes(cols):
    """(t, mode) at every mode change, to shade the plots."""
    out, last = [], None
    for t, m in zip(cols["t_s"], cols["mode"]):
        if m != last:
            out.append((t, m))
            last = m
    return out


def _annotate(ax, changes) -> None:
    for t, m in changes[1:]:
        ax.axvline(t, color="0.6", lw=0.6, ls=":")
        ax.annotate(m, (t, 1.0), xycoords=("data", "axes fraction"), fontsize=6,
                    rotation=90, va="top", ha="right", color="0.4")


def plot_vehicle(csv_path: Path, out_dir: Path, plt) -> list[Path]:
    c = read_truth(csv_path)
    t = c["t_s"]
    stem = csv_path.stem
    changes = _mode_changes(c)
    written = []

    def fig(name, rows, title):
        f, axes = plt.subplots(len(rows), 1, sharex=True, figsize=(9, 2.2 * len(rows)),
                               squeeze=False)
        for ax, (ylabel, series) in zip(axes[:, 0], rows):
            for label, ys in series:
                ax.plot(t, ys, lw=1.0, label=label)
            ax.set_ylabel(ylabel)
            ax.grid(True, lw=0.3)
            ax.legend(loc="upper right", fontsize=7, ncol=4)
            _annotate(ax, changes)
        axes[-1, 0].set_xlabel("sim time [s]")
        f.suptitle(f"{stem}: {title}")
        f.tight_layout()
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
        ("Euler [deg]", [(k, [x * deg for x in c[k]]) for k in ("roll", "pitch", "yaw")]),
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Plot a sitl run's ground-truth CSV logs.")
    ap.add_argument("run_dir", metavar="RUN_DIR", help="a run folder under the log dir")
    ap.add_argument("--out", metavar="DIR", default=None, help="write PNGs here (default RUN_DIR)")
    ap.add_argument("--sysid", type=int, default=None, help="only this vehicle")
    a = ap.parse_args(argv)
    run = Path(a.run_dir)
    pattern = f"sysid{a.sysid}.csv" if a.sysid is not None else "sysid*.csv"
    csvs = sorted(p for p in run.glob(pattern) if not p.stem.endswith("-events"))
    if not csvs:
        print(f"plot_flight: error: no {pattern} in {run}", file=sys.stderr)
        return 2
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("plot_flight: error: matplotlib is not installed (pip install -e '.[plot]')",
              file=sys.stderr)
        return 2
    out = Path(a.out) if a.out else run
    out.mkdir(parents=True, exist_ok=True)
    for p in csvs:
        for w in plot_vehicle(p, out, plt):
            print(w)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
