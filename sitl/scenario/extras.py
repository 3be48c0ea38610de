"""Optional dependencies (pyproject's extras): whether one is installed, and the one line
that names the extra to install. `sitl test` and `sitl campaign` check before any work, so
a missing extra is a note (the feature is skipped) or one error line, never a traceback."""
from __future__ import annotations

import importlib

#: module -> (extra, what it enables)
EXTRAS = {
    "tqdm": ("campaign", "the progress bar"),
    "distributed": ("campaign", "--cluster (Dask)"),
    "matplotlib": ("plot", "PNG plots and heat maps"),
}


def missing(module: str) -> str | None:
    """None when ``module`` imports, else "<module> is not installed (pip install -e
    '.[<extra>]')". An import that fails for another reason counts as missing too."""
    try:
        importlib.import_module(module)
        return None
    except ImportError:
        extra = EXTRAS[module][0]
        return f"{module} is not installed (pip install -e '.[{extra}]')"
