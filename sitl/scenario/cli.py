"""`sitl test` and `sitl campaign` subcommands.

`register(subparsers)` is called by sitl/cli.py (this module never imports it). Heavy imports (pymavlink, matplotlib,
tqdm, dask) happen inside the handlers so `sitl --help` stays fast.
"""
from __future__ import annotations

import argparse
import sys

from sitl.run import MAX_SYSID, nonneg_int, pos_int, speed_arg


def _speed(text: str) -> str:
    """Validated as `sitl run --speed` validates it; kept as text for the emulator's command line."""
    speed_arg(text)
    return text


def _pool(text: str) -> tuple[int, ...]:
    try:
        a, _, b = text.partition("-")
        lo, hi = int(a), int(b or a)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected A-B (instance numbers), got {text!r}") from None
    if not 0 <= lo <= hi or lo <= 10 <= hi:
        raise argparse.ArgumentTypeError(f"bad instance range {text!r} (10 is never used)")
    if hi > MAX_SYSID - 1:
        raise argparse.ArgumentTypeError(f"instance {hi} would get sysid {hi + 1}, outside "
                                         f"MAV_SYS_ID's 1..{MAX_SYSID}")
    return tuple(range(lo, hi + 1))


def register(subparsers) -> None:
    """Add the `test` and `campaign` subcommands to an argparse subparsers object."""
    p = subparsers.add_parser(
        "test", help="run scripted pass/fail scenarios against the emulator over MAVLink",
        description="Run each SCENARIO.yaml against a fresh emulator driven over MAVLink; "
                    "exit code 1 if any scenario fails, 2 if a scenario file is invalid.")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO.yaml")
    p.add_argument("--junit", metavar="FILE", help="write a JUnit XML report")
    p.add_argument("--speed", type=_speed, default="max",
                   help="sim speed factor or 'max' (default max; all timing is sim time)")
    p.add_argument("--report-dir", metavar="DIR", default="sitl-test-report",
                   help="per-scenario plot and logs go to DIR/<name>/ (default sitl-test-report)")
    p.add_argument("--instance", type=nonneg_int, default=None,
                   help="first emulator instance number (default: a free one of 18-27)")
    p.add_argument("--jobs", type=pos_int, default=1, help="scenarios run in parallel (default 1)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-lockstep", action="store_true",
                   help="free-running emulator: steps act after the client's own latency "
                        "(default: lockstep, every step at an exact sim time)")
    p.set_defaults(func=_cmd_test)

    c = subparsers.add_parser(
        "campaign", help="sweep Lambda faults over a base scenario; CSV, summary, heatmaps",
        description="Run the cross product of a campaign's sweep axes, each run an isolated "
                    "emulator, N in parallel; results in DIR/results.csv and heatmap PNGs.")
    c.add_argument("spec", metavar="SPEC.yaml")
    c.add_argument("--jobs", type=pos_int, default=None, help="parallel runs (default: cores)")
    c.add_argument("--out", metavar="DIR", default=None,
                   help="output directory (default campaign-<spec name>)")
    c.add_argument("--resume", action="store_true", help="skip runs already in the CSV")
    c.add_argument("--force", action="store_true",
                   help="start over: replace the results of an earlier run in DIR")
    c.add_argument("--speed", type=_speed, default="max", help="sim speed factor or 'max'")
    c.add_argument("--cluster", metavar="ADDRESS", default=None,
                   help="Dask scheduler address (tcp://host:port): spread runs over that cluster")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.add_argument("--no-lockstep", action="store_true",
                   help="free-running emulators (default: lockstep, faults at exact sim times)")
    c.add_argument("--instances", type=_pool, default=None, metavar="A-B",
                   help="emulator instance numbers the runs may take (default 18-27)")
    c.add_argument("--launcher", choices=("fork", "spawn"), default=None,
                   help="how each run's emulator starts: spawn = `python -m sitl run` child; "
                        "fork = the same `sitl run` in a child forked from the preloaded worker "
                        "(default fork locally, spawn on a cluster)")
    c.add_argument("--limit", type=pos_int, default=None, metavar="N",
                   help="only the first N runs of the cross product (trials, benchmarks)")
    c.add_argument("--keep-runs", action="store_true",
                   help="keep every run's logs and telemetry in DIR/runs/<run id>/")
    c.set_defaults(func=_cmd_campaign)


def _cmd_test(args: argparse.Namespace) -> int:
    from sitl.scenario.runner import main_test
    return main_test(args)


def _cmd_campaign(args: argparse.Namespace) -> int:
    from sitl.scenario.campaign import main_campaign
    return main_campaign(args)


def main(argv: list[str] | None = None) -> int:
    """Standalone entry (``python -m sitl.scenario.cli test ...``) for use before sitl/cli.py."""
    ap = argparse.ArgumentParser(prog="sitl")
    sub = ap.add_subparsers(dest="command", required=True)
    register(sub)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
