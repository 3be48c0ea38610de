"""What goes into the plots, apart from the drawing: heat-map grids, unwrapped angles,
mode spans and label lanes. No matplotlib here, so tests can check the data directly
(the drawing is in `sitl.scenario.report` and tools/plot_flight.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

# campaign outcomes as numbers (heat maps, the summary table), worst last
OUTCOME_CODE = {"pass": 0, "fail": 1, "error": 2, "crash": 3}
# one colour per outcome (categorical: no colour bar, no in-between values)
OUTCOME_COLORS = {"pass": "#2ca02c", "fail": "#ff9f1c", "error": "#8c8c8c", "crash": "#d62728"}
# heat-map cells that have no value on the survivors' scale
CRASH_COLOR, ERROR_COLOR = "#3a3a3a", "#d9d9d9"
# mode bands in flight plots: light colours, in order of first appearance
MODE_COLORS = ("#a6cee3", "#b2df8a", "#fdbf6f", "#cab2d6", "#fb9a99", "#ffff99",
               "#8dd3c7", "#bebada", "#fccde5", "#d9d9d9")


@dataclass
class HeatGrid:
    """A y-by-x grid of one value, worst run per cell (over the other sweep axes).

    Numeric values (``categorical`` False): ``grid`` holds the worst value of the cell's
    survivors (runs that neither crashed nor errored); a cell with a crash is marked
    "crash", else one with an error "error" (as the summary table does), and its value is
    NaN so it stays off the colour scale. ``outcome_code``: ``grid`` holds the worst
    outcome code of the cell, ``marks`` stay empty."""

    x: str                 # the sweep axes across and up
    y: str
    xs: list               # their values, sorted
    ys: list
    value: str
    categorical: bool
    grid: list = field(default_factory=list)     # [i_y][j_x] float, NaN = nothing to colour
    marks: list = field(default_factory=list)    # [i_y][j_x] "" | "crash" | "error"
    failed: list = field(default_factory=list)   # [i_y][j_x] a survivor failed expectations
    counts: dict = field(default_factory=dict)   # runs per outcome

    def limits(self) -> tuple[float, float] | None:
        """Colour limits: min and max over the coloured (survivor) cells; None if none."""
        vals = [g for row in self.grid for g in row if not math.isnan(g)]
        return (min(vals), max(vals)) if vals else None


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def sort_key(v):
    """Numbers in numeric order, then text."""
    try:
        return (0, float(v), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(v))


def _crashed(r: dict) -> bool:
    return r.get("outcome") == "crash" or str(r.get("crashed")) in ("1", "True", "true")


def heat_grid(rows: list[dict], x: str, y: str, value: str, mark_crash: bool = True) -> HeatGrid:
    """The grid a heat map draws (see `HeatGrid`). ``mark_crash`` False: crashed and
    errored runs count as ordinary values."""
    xs = sorted({r[x] for r in rows}, key=sort_key)
    ys = sorted({r[y] for r in rows}, key=sort_key)
    cat = value == "outcome_code"
    g = HeatGrid(x, y, xs, ys, value, cat, [[math.nan] * len(xs) for _ in ys],
                 [[""] * len(xs) for _ in ys], [[False] * len(xs) for _ in ys],
                 {o: 0 for o in OUTCOME_CODE})
    for r in rows:
        i, j = ys.index(r[y]), xs.index(r[x])
        outcome = "crash" if _crashed(r) else r.get("outcome", "error")
        g.counts[outcome] = g.counts.get(outcome, 0) + 1
        if cat:
            v = float(OUTCOME_CODE.get(outcome, OUTCOME_CODE["error"]))
        elif mark_crash and outcome in ("crash", "error"):
            if g.marks[i][j] != "crash":
                g.marks[i][j] = outcome
            continue
        else:
            v = _num(r.get(value))
            g.failed[i][j] |= outcome == "fail"
        if not math.isnan(v):
            g.grid[i][j] = v if math.isnan(g.grid[i][j]) else max(g.grid[i][j], v)
    for i, row in enumerate(g.marks):  # a marked cell is off the scale, whatever else ran
        for j, m in enumerate(row):
            if m:
                g.grid[i][j] = math.nan
    return g


def unwrap_deg(angles_rad) -> list[float]:
    """Angles [rad] as degrees without the +/-180 deg wrap: each sample is moved by whole
    turns to within 180 deg of the one before (a heading turning past south keeps going
    instead of jumping to the other edge of the plot)."""
    out: list[float] = []
    shift = 0.0   # whole turns added so far [deg]
    for a in angles_rad:
        d = math.degrees(a) + shift
        if out:
            turns = round((d - out[-1]) / 360.0)
            d -= 360.0 * turns
            shift -= 360.0 * turns
        out.append(d)
    return out


def mode_spans(t: list[float], modes: list[str]) -> list[tuple[float, float, str]]:
    """(start, end, mode) for each stretch of one mode; the last ends at the last sample."""
    spans: list[tuple[float, float, str]] = []
    for ti, m in zip(t, modes):
        if spans and spans[-1][2] == m:
            continue
        if spans:
            spans[-1] = (spans[-1][0], ti, spans[-1][2])
        spans.append((ti, ti, m))
    if spans:
        spans[-1] = (spans[-1][0], t[-1], spans[-1][2])
    return spans


def mode_colors(spans) -> dict[str, str]:
    """One colour per mode, in order of first appearance (the same on every figure of a run)."""
    colors: dict[str, str] = {}
    for _t0, _t1, m in spans:
        if m not in colors:
            colors[m] = MODE_COLORS[len(colors) % len(MODE_COLORS)]
    return colors


def label_lanes(starts: list[float], widths: list[float], gap: float = 0.0) -> list[int]:
    """Lane (0, 1, ...) per label so labels in one lane do not overlap: a label starting
    at ``starts[k]`` and ``widths[k]`` long (same units) goes into the first lane free by
    then. Labels must come in order of start."""
    ends: list[float] = []   # per lane, where its last label ends
    lanes = []
    for s, w in zip(starts, widths):
        for k, e in enumerate(ends):
            if s >= e + gap:
                ends[k] = s + w
                lanes.append(k)
                break
        else:
            ends.append(s + w)
            lanes.append(len(ends) - 1)
    return lanes
