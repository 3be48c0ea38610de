"""Reports: JUnit XML for `sitl test`, a PNG per scenario run, heatmaps for campaigns.

matplotlib runs with the Agg backend (no display needed).
"""
from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET
from pathlib import Path

# campaign outcomes as numbers (heat maps, the summary table)
OUTCOME_CODE = {"pass": 0, "fail": 1, "error": 2, "crash": 3}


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
    """Track (north/east with waypoints and home), height, tilt and heading over sim time,
    with the actions (faults in red) marked."""
    plt = _plt()
    tr, rec = res.trace, res.record
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    a = ax[0][0]
    a.plot(tr.e, tr.n, lw=1.2, label="flown")
    if rec.waypoints:
        a.plot([w[1] for w in rec.waypoints], [w[0] for w in rec.waypoints], "s--", ms=6,
               mfc="none", color="tab:green", lw=0.8, label="waypoints")
    a.plot([0], [0], "k^", label="home")
    a.set_xlabel("east [m]"); a.set_ylabel("north [m]"); a.set_aspect("equal", "datalim")
    a.legend(fontsize=8); a.grid(alpha=0.3); a.set_title("track")
    h = [-x for x in tr.d]
    a = ax[0][1]
    a.plot(tr.t, h, lw=1.2)
    a.set_xlabel("sim time [s]"); a.set_ylabel("height above home [m]"); a.grid(alpha=0.3)
    a.set_title("height")
    tilt = [tr.tilt_deg(i) for i in range(len(tr))]
    ax[1][0].plot(tr.t, tilt, lw=1)
    ax[1][0].set_xlabel("sim time [s]"); ax[1][0].set_ylabel("tilt [deg]")
    ax[1][0].grid(alpha=0.3); ax[1][0].set_title("tilt")
    ax[1][1].plot(tr.t, [math.degrees(y) % 360 for y in tr.yaw], ".", ms=1)
    ax[1][1].set_xlabel("sim time [s]"); ax[1][1].set_ylabel("heading [deg]")
    ax[1][1].set_ylim(0, 360); ax[1][1].grid(alpha=0.3); ax[1][1].set_title("heading")
    for t, _key, action, detail in rec.actions:
        fault = action in ("lambda", "fail_motor")
        for sub in (ax[0][1], ax[1][0]):
            sub.axvline(t, color="tab:red" if fault else "0.7", lw=0.8, ls="-" if fault else ":")
        if action not in ("wait", "delay"):
            ax[0][1].annotate(f"{action} {detail}"[:28], (t, 0), rotation=90, fontsize=6,
                              va="bottom", ha="right", color="tab:red" if fault else "0.4")
    if res.metrics.crash_t is not None:
        ax[0][1].axvline(res.metrics.crash_t, color="k", lw=1.5)
    verdict = "PASS" if res.passed else "FAIL: " + "; ".join(res.failures)[:160]
    fig.suptitle(f"{res.name} — {verdict}", fontsize=10,
                 color="tab:green" if res.passed else "tab:red")
    fig.text(0.01, 0.005, f"source: {tr.source}", fontsize=6, color="0.5")
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def heatmap(rows: list[dict], x: str, y: str, value: str, path: str | Path, title: str,
            unit: str = "", mark_crash: bool = True) -> bool:
    """A y-by-x grid of ``value`` (worst over the other axes); crashed cells marked X.
    Returns False if there is nothing to draw."""
    xs = sorted({r[x] for r in rows}, key=_sort_key)
    ys = sorted({r[y] for r in rows}, key=_sort_key)
    if not xs or not ys:
        return False
    grid = [[math.nan] * len(xs) for _ in ys]
    crash = [[False] * len(xs) for _ in ys]
    for r in rows:
        i, j = ys.index(r[y]), xs.index(r[x])
        v = _num(r.get(value))
        if not math.isnan(v):
            grid[i][j] = v if math.isnan(grid[i][j]) else max(grid[i][j], v)
        crash[i][j] |= str(r.get("crashed")) in ("1", "True", "true")
    plt = _plt()
    import matplotlib.patheffects as pe
    fig, ax = plt.subplots(figsize=(1.2 + 0.9 * len(xs), 1.2 + 0.6 * len(ys)))
    im = ax.imshow(grid, cmap="viridis_r" if value != "outcome_code" else "RdYlGn_r",
                   aspect="auto", origin="lower")
    ax.set_xticks(range(len(xs)), [str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [str(v) for v in ys])
    ax.set_xlabel(x); ax.set_ylabel(y)
    for i in range(len(ys)):
        for j in range(len(xs)):
            g = grid[i][j]
            txt = "X" if (mark_crash and crash[i][j]) else ("" if math.isnan(g) else f"{g:.2g}")
            if txt == "X":  # white with a black outline: readable on any colour
                ax.text(j, i, txt, ha="center", va="center", fontsize=11, fontweight="bold",
                        color="white", path_effects=[pe.withStroke(linewidth=2.5,
                                                                   foreground="black")])
                continue
            dark = not math.isnan(g) and im.norm(g) > 0.5  # viridis_r: high = dark
            ax.text(j, i, txt, ha="center", va="center", fontsize=8,
                    color="white" if dark else "black")
    fig.colorbar(im, ax=ax, label=f"{value} [{unit}]" if unit else value)
    ax.set_title(title + ("  (X = crash)" if mark_crash else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return True


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _sort_key(v):
    try:
        return (0, float(v), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(v))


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
