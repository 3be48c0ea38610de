"""Reports: JUnit XML for `sitl test`, a PNG per scenario run, heatmaps for campaigns.

matplotlib runs with the Agg backend (no display needed).
"""
from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET
from pathlib import Path

from sitl.scenario.plotting import (CRASH_COLOR, ERROR_COLOR, OUTCOME_CODE, OUTCOME_COLORS,
                                    HeatGrid, heat_grid, label_lanes, unwrap_deg)


def write_junit(results, path: str | Path) -> None:
    """One <testcase> per scenario; a failure names each failed expectation with the
    measured value and its limit."""
    failures = sum(not r.passed for r in results)
    suite = ET.Element("testsuite", name="sitl-scenarios", tests=str(len(results)),
                       failures=str(failures), errors="0",
                       time=f"{sum(r.wall_time for r in results):.3f}")
    for r in results:
        case = ET.SubElement(suite, "testcase", classname="sitl.scenario", name=r.name,
                             time=f"{r.wall_time:.3f}", file=r.path)
        lines = [c.line() + ("" if c.ok else "  <-- FAILED") for c in r.checks]
        if r.error:
            lines.insert(0, f"timeline: {r.error}")
        if not r.passed:
            fail = ET.SubElement(case, "failure", message="; ".join(r.failures)[:1000],
                                 type="ExpectationFailed")
            fail.text = "\n".join(lines)
        props = ET.SubElement(case, "properties")
        for c in r.checks:
            if c.measured is not None:
                ET.SubElement(props, "property", name=f"{c.name}.measured",
                              value=f"{c.measured:.6g}")
            if c.limit is not None:
                ET.SubElement(props, "property", name=f"{c.name}.limit", value=f"{c.limit:.6g}")
        ET.SubElement(case, "system-out").text = "\n".join(lines) + (
            f"\nartifacts: {r.out_dir}" if r.out_dir else "")
    tree = ET.ElementTree(ET.Element("testsuites"))
    tree.getroot().append(suite)
    ET.indent(tree)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    tree.write(path, encoding="utf-8", xml_declaration=True)


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_run(res, path: str | Path) -> None:
    """Track (north/east with waypoints and home) beside height, tilt and heading over sim
    time; the actions (faults in red) are labelled in a strip above, in lanes so no two
    labels overlap; the heading is unwrapped (no jumps at +/-180 deg)."""
    plt = _plt()
    tr, rec = res.trace, res.record
    acts = [(t, action, f"{action} {detail}".strip()[:32]) for t, _k, action, detail
            in rec.actions if action not in ("wait", "delay")]
    if res.metrics.crash_t is not None:
        acts.append((res.metrics.crash_t, "crash", "CRASH"))
    acts.sort()
    t_end = max(tr.t[-1] if tr.t else 0.0, acts[-1][0] if acts else 0.0, 1e-3)
    t0 = min(tr.t[0] if tr.t else 0.0, 0.0)
    n_lanes = max(label_lanes([a[0] for a in acts], [len(a[2]) * 0.012 * (t_end - t0)
                                                      for a in acts]) + [0]) + 1
    fig = plt.figure(figsize=(12, 8))
    gs = fig.add_gridspec(4, 2, height_ratios=[0.25 + 0.22 * n_lanes, 1, 1, 1],
                          width_ratios=[1, 1.25])
    a = fig.add_subplot(gs[:, 0])
    a.plot(tr.e, tr.n, lw=1.2, label="flown")
    if rec.waypoints:
        a.plot([w[1] for w in rec.waypoints], [w[0] for w in rec.waypoints], "s--", ms=6,
               mfc="none", color="tab:green", lw=0.8, label="waypoints")
    a.plot([0], [0], "k^", label="home")
    a.set_xlabel("east [m]"); a.set_ylabel("north [m]"); a.set_aspect("equal", "datalim")
    a.legend(fontsize=8); a.grid(alpha=0.3); a.set_title("track")
    strip = fig.add_subplot(gs[0, 1])
    h_ax = fig.add_subplot(gs[1, 1], sharex=strip)
    tilt_ax = fig.add_subplot(gs[2, 1], sharex=strip)
    yaw_ax = fig.add_subplot(gs[3, 1], sharex=strip)
    h_ax.plot(tr.t, [-x for x in tr.d], lw=1.2)
    h_ax.set_ylabel("height above\nhome [m]")
    tilt_ax.plot(tr.t, [tr.tilt_deg(i) for i in range(len(tr))], lw=1)
    tilt_ax.set_ylabel("tilt [deg]")
    yaw = unwrap_deg(tr.yaw)
    yaw_ax.plot(tr.t, yaw, lw=1.2)
    yaw_ax.set_ylabel("heading [deg]\n(unwrapped)")
    span = max(yaw) - min(yaw) if yaw else 0.0
    if 180 < span <= 1440:  # ticks at whole quarter / half turns read best
        from matplotlib.ticker import MultipleLocator
        yaw_ax.yaxis.set_major_locator(MultipleLocator(90 if span <= 540 else 180))
    yaw_ax.set_xlabel("sim time [s]")
    for sub in (h_ax, tilt_ax, yaw_ax):
        sub.grid(alpha=0.3)
        for t, action, _ in acts:
            style = _ACTION_STYLE.get(action, _ACTION_STYLE[None])
            sub.axvline(t, color=style[0], lw=style[1], ls=style[2])
    for sub in (strip, h_ax, tilt_ax):
        sub.tick_params(labelbottom=False)
    strip.set_xlim(t0, t_end * 1.02)
    strip.set_yticks([]); strip.set_title("actions (faults red)", fontsize=9, loc="left")
    for side in ("left", "right", "top"):
        strip.spines[side].set_visible(False)
    texts = []
    for t, action, label in acts:
        color = _ACTION_STYLE.get(action, _ACTION_STYLE[None])[0]
        strip.axvline(t, color=color, lw=0.8, ls=":")
        texts.append(strip.text(t, 0, " " + label, fontsize=7, va="center", ha="left",
                                color="0.25" if color == "0.6" else color, clip_on=False))
    verdict = "PASS" if res.passed else "FAIL: " + "; ".join(res.failures)[:160]
    fig.suptitle(f"{res.name} — {verdict}", fontsize=10,
                 color="tab:green" if res.passed else "tab:red")
    fig.text(0.01, 0.005, f"source: {tr.source}", fontsize=6, color="0.5")
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    _stack_labels(fig, strip, texts)
    fig.savefig(path, dpi=90)
    plt.close(fig)


# action -> (line colour, width, style) in the time plots
_ACTION_STYLE = {"lambda": ("tab:red", 0.9, "-"), "fail_motor": ("tab:red", 0.9, "-"),
                 "crash": ("k", 1.5, "-"), None: ("0.6", 0.7, ":")}


def _stack_labels(fig, ax, texts) -> None:
    """Put the strip's labels into lanes by their drawn widths, so none overlaps another."""
    if not texts:
        return
    renderer = fig.canvas.get_renderer()
    x0, x1 = ax.get_xlim()
    px_per_x = ax.get_window_extent(renderer).width / (x1 - x0)
    widths = [tx.get_window_extent(renderer).width / px_per_x for tx in texts]
    lanes = label_lanes([tx.get_position()[0] for tx in texts], widths)
    for tx, lane in zip(texts, lanes):
        tx.set_y(lane)
    ax.set_ylim(max(lanes) + 0.6, -0.6)   # first lane on top


def heatmap(rows: list[dict], x: str, y: str, value: str, path: str | Path, title: str,
            unit: str = "", mark_crash: bool = True) -> bool:
    """A y-by-x grid of ``value`` (worst over the other axes, see `heat_grid`). Numbers are
    coloured on the survivors' scale, crash / error cells hatched in their own colour with
    a legend; ``outcome_code`` gets one colour per outcome and a legend. Returns False if
    there is nothing to draw."""
    g = heat_grid(rows, x, y, value, mark_crash)
    if not g.xs or not g.ys:
        return False
    fig = heatmap_figure(g, title, unit)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    _plt().close(fig)
    return True


def _runs(n: int) -> str:
    return f"{n} run" + ("" if n == 1 else "s")


def heatmap_figure(g: HeatGrid, title: str, unit: str = ""):
    """The matplotlib figure of a `HeatGrid` (the caller saves and closes it)."""
    plt = _plt()
    import numpy as np
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch, Rectangle
    nx, ny = len(g.xs), len(g.ys)
    fig, ax = plt.subplots(figsize=(max(4.5, 1.6 + 0.9 * nx), max(2.8, 1.4 + 0.55 * ny)))
    data = np.ma.masked_invalid(np.array(g.grid, dtype=float))
    handles = []
    if g.categorical:
        names = list(OUTCOME_CODE)
        cmap = ListedColormap([OUTCOME_COLORS[o] for o in names],
                              name="outcome").with_extremes(bad="white")
        norm = BoundaryNorm([c - 0.5 for c in range(len(names) + 1)], cmap.N)
        im = ax.imshow(data, cmap=cmap, norm=norm, aspect="auto", origin="lower")
        handles = [Patch(facecolor=OUTCOME_COLORS[o], edgecolor="0.3",
                         label=f"{o} ({_runs(g.counts.get(o, 0))})") for o in names]
    else:
        cmap = plt.get_cmap("viridis_r").with_extremes(bad="white")
        lim = g.limits() or (0.0, 1.0)
        im = ax.imshow(data, cmap=cmap, vmin=lim[0], vmax=lim[1], aspect="auto",
                       origin="lower")
        label = f"{g.value} [{unit}]" if unit else g.value
        fig.colorbar(im, ax=ax, label=label + "\n(survivors)")
    for i in range(ny):
        for j in range(nx):
            v, mark = g.grid[i][j], g.marks[i][j]
            if mark:
                face, text, ink = ((CRASH_COLOR, "CRASH", "white") if mark == "crash"
                                   else (ERROR_COLOR, "ERR", "black"))
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor=face,
                                       edgecolor="white", hatch="//", lw=0.0))
                ax.text(j, i, text, ha="center", va="center", fontsize=8, fontweight="bold",
                        color=ink, bbox={"boxstyle": "round,pad=0.15", "fc": face, "ec": "none"})
                continue
            if math.isnan(v):
                continue
            if g.categorical:
                name = next(o for o, c in OUTCOME_CODE.items() if c == v)
                text = name.upper() if name != "pass" else name
                dark = name in ("crash", "error")
            else:
                text = f"{v:.2g}" + ("*" if g.failed[i][j] else "")
                dark = im.norm(v) > 0.5  # viridis_r: high = dark
            ax.text(j, i, text, ha="center", va="center", fontsize=8,
                    color="white" if dark else "black")
    if not g.categorical:
        n_crash = sum(m == "crash" for row in g.marks for m in row)
        n_err = sum(m == "error" for row in g.marks for m in row)
        if n_crash:
            handles.append(Patch(facecolor=CRASH_COLOR, hatch="//", edgecolor="white",
                                 label=f"crash ({_runs(g.counts['crash'])}, off the scale)"))
        if n_err:
            handles.append(Patch(facecolor=ERROR_COLOR, hatch="//", edgecolor="white",
                                 label=f"error ({_runs(g.counts['error'])})"))
        if any(f for row in g.failed for f in row):
            handles.append(Patch(facecolor="none", edgecolor="none",
                                 label="* failed expectations"))
    ax.set_xticks(range(nx), [str(v) for v in g.xs])
    ax.set_yticks(range(ny), [str(v) for v in g.ys])
    ax.set_xlabel(g.x); ax.set_ylabel(g.y)
    ax.set_title(title, fontsize=9)
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.18),
                  ncol=min(len(handles), 4 if g.categorical else 2), fontsize=8,
                  frameon=False)
    fig.tight_layout()
    return fig


# --- campaign results ---------------------------------------------------------------
def read_rows(path: Path) -> list[dict]:
    """Rows of a results CSV; a truncated last line (killed writer) is ignored."""
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        return [row for row in r if row.get("run_id") and None not in row.values()
                and row.get("failures") is not None]


def _row_key(r: dict, onsets: int, durations: int = 1) -> str:
    key = r["motors"]
    if r.get("params"):
        key += " " + r["params"]
    if onsets > 1:
        key += f" t={r['onset']}"
    if durations > 1:
        key += f" d={r.get('duration', '')}"
    return key


def summary_table(rows: list[dict]) -> str:
    """(motors, params, onset, duration) x lambda: worst max altitude error [m], or
    CRASH / ERR."""
    n_on = len({r["onset"] for r in rows})
    n_dur = len({r.get("duration") for r in rows})
    rows = [{**r, "motors": _row_key(r, n_on, n_dur)} for r in rows]
    ms = sorted({r["motors"] for r in rows})
    width = max([16] + [len(m) + 2 for m in ms])
    ls = sorted({float(r["lambda"]) for r in rows}, reverse=True)
    counts = {o: sum(r["outcome"] == o for r in rows) for o in OUTCOME_CODE}
    lines = [f"{len(rows)} runs: " + ", ".join(f"{v} {k}" for k, v in counts.items()),
             "worst altitude error after the fault [m] (CRASH / ERR / FAIL* = failed expectations)",
             "motors \\ lambda".ljust(width) + "".join(f"{lam:>9g}" for lam in ls)]
    for m in ms:
        cells = []
        for lam in ls:
            rs = [r for r in rows if r["motors"] == m and float(r["lambda"]) == lam]
            if not rs:
                cells.append(f"{'-':>9}")
            elif any(r["outcome"] == "crash" for r in rs):
                cells.append(f"{'CRASH':>9}")
            elif any(r["outcome"] == "error" for r in rs):
                cells.append(f"{'ERR':>9}")
            else:
                errs = [float(r["max_alt_err"]) for r in rs if r["max_alt_err"] not in ("", "nan")]
                star = "*" if any(r["outcome"] == "fail" for r in rs) else " "
                cells.append(f"{max(errs):>8.2f}{star}" if errs else f"{'n/a':>9}")
        lines.append(f"{m:<{width}}" + "".join(cells))
    return "\n".join(lines)
