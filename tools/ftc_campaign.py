#!/usr/bin/env python3
"""The grid of configs/campaigns/ftc_modes.yaml (and collective_alt_mode.yaml) flown
in-process on `sitl.vehicle.Vehicle` (no sockets, default vehicle and sensor noise, seed
0), with what the socket campaign cannot see: the motor estimator's time to detection.

    python tools/ftc_campaign.py [--motors 1 2 3 4] [--out logs/ftc_campaign]

Timeline as ftc_forward_base.yaml: take off to 10 m, at t = 20 s goto 250 m north at the
cruise speed (5 m/s); the fault lambda_motor = lam at onset 15 s (hover) or 30 s (forward
flight), flown WATCH_S = 10 s after it (the socket campaign flies on to t = 45 s). Per
run: outcome (0 pass, 1 altitude error > 1.5 m, 3 crash),
max altitude error after the fault [m], time to detection [s] (the faulted motor flagged
degraded by the estimator, or the rotor-loss law engaged, whichever first; blank: never),
max tilt [deg]. Writes runs.csv, tables.md and heat-map PNGs into --out.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tests.diag_flights import run, until, vehicle  # noqa: E402
from tests.flight_helpers import tilt  # noqa: E402

LAMBDAS = (1.0, 0.8, 0.6, 0.5, 0.4, 0.2, 0.0)
MODES = (0, 1, 2, 3)
ONSETS = {"hover": 15.0, "forward": 30.0}
WATCH_S = 10.0      # [s] flown after the fault


def fly(motors, lam: float, onset: float, params: dict) -> dict:
    v = vehicle(0, params)
    run(v, 0.2)
    assert v.arm().ok and v.takeoff(10.0).ok
    until(v, lambda v: v.mode.name == "HOLD", 30.0)
    out = {"alt_err": 0.0, "t_detect": None, "tilt": 0.0, "false_flags": 0}
    goto_done = False
    while v.t_us < onset * 1e6:
        if not goto_done and v.t_us >= 20e6:
            n, e, d = v.state.pos_ned
            assert v.goto(250.0, 0.0, d).ok
            goto_done = True
        v.tick()
    d0 = v.state.pos_ned[2]
    for m in motors:
        assert v.set_fault(m, lam) is None
    t0 = v.t_us
    ms = [m - 1 for m in motors]
    while v.t_us < (onset + WATCH_S) * 1e6 and not v.crashed:
        if not goto_done and v.t_us >= 20e6:
            assert v.goto(250.0, 0.0, d0).ok
            goto_done = True
        v.tick()
        out["alt_err"] = max(out["alt_err"], abs(v.state.pos_ned[2] - d0))
        if not v.state.on_ground:
            out["tilt"] = max(out["tilt"], math.degrees(tilt(v)))
        if out["t_detect"] is None and lam < 1.0:
            d = v.diagnosis
            if (d is not None and any(d.degraded[i] for i in ms)) or \
                    v.controller.ftc_engaged_motor:
                out["t_detect"] = (v.t_us - t0) / 1e6
    d = v.diagnosis
    if d is not None:
        out["false_flags"] = sum(1 for i in range(4) if d.degraded[i] and i not in ms)
    out["crashed"] = bool(v.crashed)
    out["outcome"] = 3 if v.crashed else (1 if out["alt_err"] > 1.5 else 0)
    return out


def _table(rows, onset, key, fmt, motors):
    head = "| CTL_FTC_MODE | " + " | ".join(f"λ {x:g}" for x in LAMBDAS) + " |"
    lines = [head, "|" + "---|" * (len(LAMBDAS) + 1)]
    for mode in MODES:
        cells = []
        for lam in LAMBDAS:
            vals = [r[key] for r in rows if r["onset"] == onset and r["mode"] == mode
                    and r["lambda"] == lam and r["motor"] in motors]
            vals = [x for x in vals if x not in ("", None)]
            cells.append(fmt(vals))
        lines.append(f"| {mode} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _worst(vals):
    return f"{max(vals):.2f}" if vals else "–"


def _outcomes(vals):
    if not vals:
        return "–"
    names = {0: "pass", 1: "fail", 3: "crash"}
    return "/".join(f"{names[k]}" + (f"×{vals.count(k)}" if len(set(vals)) > 1 else "")
                    for k in sorted(set(vals)))


def heatmap(rows, onset, key, path, motors):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    grid = []
    for mode in MODES:
        line = []
        for lam in LAMBDAS:
            vals = [r[key] for r in rows if r["onset"] == onset and r["mode"] == mode
                    and r["lambda"] == lam and r["motor"] in motors and r[key] != ""]
            line.append(max(vals) if vals else math.nan)
        grid.append(line)
    fig, ax = plt.subplots(figsize=(6, 3))
    im = ax.imshow(grid, aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(LAMBDAS)), [f"{x:g}" for x in LAMBDAS])
    ax.set_yticks(range(len(MODES)), [str(m) for m in MODES])
    ax.set_xlabel("lambda (faulted motor)")
    ax.set_ylabel("CTL_FTC_MODE")
    ax.set_title(f"{key} (worst over motors), onset {onset}")
    for i, line in enumerate(grid):
        for j, x in enumerate(line):
            if not math.isnan(x):
                ax.text(j, i, f"{x:.2g}", ha="center", va="center", color="w", fontsize=7)
    fig.colorbar(im, ax=ax)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--motors", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--out", default="logs/ftc_campaign")
    ap.add_argument("--modes", type=int, nargs="+", default=list(MODES))
    ap.add_argument("--skip-grid", action="store_true")
    ap.add_argument("--skip-collective", action="store_true")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    t_wall = time.monotonic()
    if not a.skip_grid:
        for onset_name, onset in ONSETS.items():
            for mode in a.modes:
                for motor in a.motors:
                    for lam in LAMBDAS:
                        r = fly([motor], lam, onset, {"CTL_FTC_MODE": mode})
                        rows.append({"onset": onset_name, "mode": mode, "motor": motor,
                                     "lambda": lam, "outcome": r["outcome"],
                                     "alt_err": round(r["alt_err"], 3),
                                     "t_detect": "" if r["t_detect"] is None
                                     else round(r["t_detect"], 3),
                                     "tilt": round(r["tilt"], 1),
                                     "false_flags": r["false_flags"]})
                        print(rows[-1], flush=True)
        with open(out / "runs.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    coll = []
    for alt_mode in () if a.skip_collective else (0, 1):
        for lam in (1.0, 0.75, 0.6):
            r = fly([1, 2, 3, 4], lam, 15.0, {"CTL_ALT_MODE": alt_mode})
            coll.append((alt_mode, lam, r))
            print("collective", alt_mode, lam, r, flush=True)
    md = [f"In-process grid, seed 0, motors {a.motors}, {time.monotonic() - t_wall:.0f} s wall.",
          ""]
    if rows:
        for onset_name in ONSETS:
            for key, fmt, title in (("outcome", _outcomes, "outcome"),
                                    ("alt_err", _worst, "max altitude error [m]"),
                                    ("t_detect", _worst, "time to detection [s]")):
                md += [f"### {onset_name}: {title} (worst over motors)", "",
                       _table(rows, onset_name, key, fmt, a.motors), ""]
                if key != "outcome" or True:
                    heatmap(rows, onset_name, key, out / f"{onset_name}_{key}.png", a.motors)
    md += ["### collective fault (all four motors), hover: CTL_ALT_MODE 0 (cascade) vs 1 "
           "(adaptive)", "", "| CTL_ALT_MODE | λ | outcome | max altitude error [m] |",
           "|---|---|---|---|"]
    for alt_mode, lam, r in coll:
        md.append(f"| {alt_mode} | {lam:g} | {_outcomes([r['outcome']])} | "
                  f"{r['alt_err']:.3f} |")
    (out / "tables.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
