import sys

import sitl

if sys.argv[1:2] == ["run"]:  # first of all: a SIGTERM during start-up is a clean stop
    sitl.catch_early_signals()

from sitl.cli import main  # noqa: E402

raise SystemExit(main())
