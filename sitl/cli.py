"""Command line: ``sitl run`` (the emulator, sitl/run.py), ``sitl test`` and ``sitl campaign``
(scenarios, sitl/scenario/cli.py). The top of the import graph: nothing in sitl imports it.

Usage errors print one line and exit with code 2 (see sitl/run.py for the exit codes).
"""
from __future__ import annotations

import sys

from sitl import __version__
from sitl.run import EXIT_USAGE, Parser, add_run_parser


def build_parser() -> Parser:
    ap = Parser(prog="sitl", description="MAVLink SITL quadrotor emulator (PX4-flavoured) with "
                                         "per-motor effectiveness faults.")
    ap.add_argument("--version", action="version", version=f"sitl {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    add_run_parser(sub)
    from sitl.scenario import cli as scenario_cli  # `test` and `campaign`

    scenario_cli.register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["run"]:   # the same parser and command, without the scenario CLI
        from sitl.run import main as run_main
        return run_main(argv)
    ap = build_parser()
    args = ap.parse_args(argv)
    if getattr(args, "func", None) is None:
        ap.print_help(sys.stderr)
        return EXIT_USAGE
    return args.func(args)
