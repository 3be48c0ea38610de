"""A non-editable install (`pip install .`) carries the default config: the wheel's
sitl/data/default.yaml is configs/default.yaml, byte for byte, and the loader finds it when
there is no repo around the package."""
from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_package_data_is_the_repo_default_config():
    link = REPO / "sitl" / "data" / "default.yaml"
    assert link.read_bytes() == (REPO / "configs" / "default.yaml").read_bytes()


def test_wheel_carries_the_default_config_and_runs_without_the_repo(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                        "--no-build-isolation", "-w", str(tmp_path / "whl"), str(REPO)],
                       capture_output=True, text=True, timeout=300)
    if r.returncode != 0 and "bdist_wheel" in r.stdout + r.stderr:
        # no `wheel` package in this environment: build with isolation (needs the index)
        r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                            str(tmp_path / "whl"), str(REPO)],
                           capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    whl, = (tmp_path / "whl").glob("sitl-*.whl")
    site = tmp_path / "site"
    with zipfile.ZipFile(whl) as z:
        assert z.read("sitl/data/default.yaml") == (REPO / "configs" / "default.yaml").read_bytes()
        for f in (REPO / "sitl" / "web" / "static").iterdir():   # the console's page
            assert z.read(f"sitl/web/static/{f.name}") == f.read_bytes(), f.name
        z.extractall(site)
    # The unpacked wheel alone (no configs/ beside it): the default config still loads.
    code = ("import sitl.config as c; cfg = c.load_config(); "
            "print(c.DEFAULT_CONFIG); print(cfg['physics.rate_hz'])")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, timeout=60, env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    path, rate = r.stdout.split()
    assert path == str(site / "sitl" / "data" / "default.yaml") and float(rate) > 0
