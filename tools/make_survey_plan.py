#!/usr/bin/env python3
"""Write configs/plans/survey.plan: a QGroundControl plan of a 100 m x 60 m lawnmower survey
(four 100 m transects 20 m apart, flown north/south at 5 m/s, 20 m above home) with a
photo every 10 m (DO_SET_CAM_TRIGG_DIST 10 m), as QGC's Survey item lays it out:

    per transect: turnaround-in (5 m before) -> entry (acceptance radius 0.5 m) ->
    DO_SET_CAM_TRIGG_DIST 10 m, trigger now -> exit -> turnaround-out (5 m after) ->
    DO_SET_CAM_TRIGG_DIST 0 (off)

so each transect gets the photos at 0, 10, ..., 100 m from its entry point (11; 44 in
all). ``planned_spots()`` gives them (local NED [m]) for tests and expectations.

    python tools/make_survey_plan.py            # rewrite the file
    python tools/make_survey_plan.py --check    # exit 1 if it is stale
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from sitl.model.frames import Home  # noqa: E402

OUT = REPO / "configs" / "plans" / "survey.plan"
HOME = (47.397742, 8.545594, 488.0)    # configs/default.yaml's home
ALT = 20.0           # [m] above home
SPEED = 5.0          # [m/s]
TRIG = 10.0          # [m]
N0, LENGTH = 20.0, 100.0               # [m] the area: north 20..120, east 0..60
EAST = (0.0, 20.0, 40.0, 60.0)         # transects
TURN = 5.0           # [m] turnaround beyond each end


def transects():
    """(entry, exit) local (n, e) of each transect, alternating direction."""
    out = []
    for j, e in enumerate(EAST):
        a, b = (N0, N0 + LENGTH) if j % 2 == 0 else (N0 + LENGTH, N0)
        out.append(((a, e), (b, e)))
    return out


def planned_spots():
    """The planned photo spots, local NED (n, e) [m], in order."""
    spots = []
    for (a, e), (b, _) in transects():
        step = TRIG if b > a else -TRIG
        spots += [(a + k * step, e) for k in range(int(LENGTH / TRIG) + 1)]
    return spots


def _wp(home, n, e, acc=0.0):
    lat, lon, _ = home.ned_to_lla(n, e, 0.0)
    return {"autoContinue": True, "command": 16, "frame": 3, "type": "SimpleItem",
            "params": [0, acc, 0, None, round(lat, 8), round(lon, 8), ALT]}


def _do(cmd, p):
    return {"autoContinue": True, "command": cmd, "frame": 2, "type": "SimpleItem",
            "params": p}


def build() -> dict:
    home = Home(*HOME)
    survey = []
    for (a, e), (b, _) in transects():
        d = 1.0 if b > a else -1.0
        survey += [_wp(home, a - d * TURN, e), _wp(home, a, e, acc=0.5),
                   _do(206, [TRIG, 0, 1, 0, 0, 0, 0]), _wp(home, b, e),
                   _wp(home, b + d * TURN, e), _do(206, [0, 0, 0, 0, 0, 0, 0])]
    for i, it in enumerate(survey):
        it["doJumpId"] = i + 3
    lat0, lon0, _ = HOME
    items = [
        {"autoContinue": True, "command": 22, "doJumpId": 1, "frame": 3, "type": "SimpleItem",
         "params": [0, 0, 0, None, lat0, lon0, ALT]},
        dict(_do(178, [1, SPEED, -1, 0, 0, 0, 0]), doJumpId=2),
        {"type": "ComplexItem", "complexItemType": "survey", "version": 5,
         "angle": 0, "entryLocation": 0, "flyAlternateTransects": False,
         "TransectStyleComplexItem": {"Items": survey, "CameraTriggerInTurnAround": False,
                                      "HoverAndCapture": False, "TurnAroundDistance": TURN,
                                      "version": 2}},
        {"autoContinue": True, "command": 20, "doJumpId": len(survey) + 3, "frame": 2,
         "type": "SimpleItem", "params": [0, 0, 0, 0, 0, 0, 0]},
    ]
    return {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2,
                        "cruiseSpeed": 15, "hoverSpeed": SPEED,
                        "plannedHomePosition": list(HOME), "items": items},
            "geoFence": {"version": 2, "polygons": [], "circles": []},
            "rallyPoints": {"version": 2, "points": []}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    text = json.dumps(build(), indent=4) + "\n"
    if args.check:
        ok = OUT.exists() and OUT.read_text() == text
        print(f"{OUT} is {'up to date' if ok else 'stale'}")
        return 0 if ok else 1
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
