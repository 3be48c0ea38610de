"""sitl/model uses numpy and the standard library only, and every module imports alone
(no import cycles); modules stay under 450 lines."""
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from tests.import_rules import imported_modules

MODEL = Path(__file__).resolve().parent.parent / "sitl" / "model"
MODULES = sorted(p for p in MODEL.glob("*.py"))
FORBIDDEN = {"asyncio", "pymavlink", "zenoh", "socket", "threading"}


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_no_io_imports_and_short(path):
    for n in imported_modules(path):
        top = n.split(".")[0]
        assert top not in FORBIDDEN, f"{path.name} imports {n}"
        assert top in {"sitl", "numpy", "math", "dataclasses", "__future__", "typing",
                       "functools", "re", "random"}, \
            f"{path.name} imports {n}"
    assert len(path.read_text().splitlines()) < 450


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_each_module_imports_first(path):
    mod = f"sitl.model.{path.stem}" if path.stem != "__init__" else "sitl.model"
    out = subprocess.run([sys.executable, "-c", f"import {mod}"], cwd=MODEL.parent.parent,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    importlib.import_module(mod)
