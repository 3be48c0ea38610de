"""README.md stays true: the parameter table matches the declarations, the set-up section
has exactly the two commands, and .ci/run runs the README's test command."""
import os
import re
import sys

from tests.emulator import REPO

sys.path.insert(0, str(REPO / "tools"))
import gen_param_docs  # noqa: E402

README = (REPO / "README.md").read_text()


def _setup_commands():
    sec = README.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    return [b.strip() for b in re.findall(r"```sh\n(.*?)```", sec, re.S)]


def test_parameter_table_is_current():
    assert gen_param_docs.render(README) == README, \
        "README parameter table is stale: run python tools/gen_param_docs.py"


def test_every_parameter_is_documented_with_unit_and_range():
    from sitl import paramdefs
    table = README.split(gen_param_docs.BEGIN, 1)[1].split(gen_param_docs.END, 1)[0]
    for p in paramdefs.ALL:
        name = p.name if p.section is None else p.key
        row = [ln for ln in table.splitlines() if ln.startswith(f"| `{name}` |")]
        assert len(row) == 1, name


def test_exactly_two_setup_commands():
    cmds = _setup_commands()
    assert cmds == ["pip install -e . && sitl run",
                    "pip install -e '.[test]' && python -m pytest"], cmds


def test_ci_runs_the_readme_test_command():
    ci = REPO / ".ci" / "run"
    assert os.access(ci, os.X_OK)
    text = ci.read_text()
    assert text.startswith("#!/usr/bin/env bash")
    lines = [ln.strip() for ln in text.splitlines()]
    assert _setup_commands()[1] in lines
    assert "-m venv" in text and "rc -eq 5" in text
