import sys

import sitl

if sys.argv[1:2] == ["run"]:  # first of all: a SIGTERM during start-up is a clean stop
    sitl.catch_early_signals()
    # the same `sitl run` parser and command as sitl/cli.py's, without the scenario CLI
    from sitl.run import main as run_main
    raise SystemExit(run_main(sys.argv[1:]))

from sitl.cli import main  # noqa: E402

raise SystemExit(main())
