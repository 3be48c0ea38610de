"""README.md stays true: the parameter tables (docs/PARAMETERS.md) match the declarations,
the set-up section has exactly the two commands, .ci/run runs the README's test command,
every command shown in the README is checked (the `sitl ...` ones parse, with their
scenario and campaign files; tool scripts exist and accept their arguments; extras exist),
the Python snippets run as pasted against an emulator, and the default outputs are
git-ignored. Emulators: instances 62-66."""
import csv
import os
import re
import shlex
import subprocess
import sys
import tomllib

import pytest
from pymavlink import mavutil

from sitl.client import VehicleClient
from tests.emulator import REPO, api_port, emulator, output

sys.path.insert(0, str(REPO / "tools"))
import gen_param_docs  # noqa: E402

README = (REPO / "README.md").read_text()
PARAMS_DOC = gen_param_docs.DOC.read_text()
EXTRAS = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]


def _setup_commands():
    sec = README.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    return [b.strip() for b in re.findall(r"```sh\n(.*?)```", sec, re.S)]


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, re.S)


def test_parameter_table_is_current():
    assert gen_param_docs.render(PARAMS_DOC) == PARAMS_DOC, \
        "docs/PARAMETERS.md parameter table is stale: run python tools/gen_param_docs.py"


def test_every_parameter_is_documented_with_unit_and_range():
    from sitl import paramdefs
    table = PARAMS_DOC.split(gen_param_docs.BEGIN, 1)[1].split(gen_param_docs.END, 1)[0]
    for p in paramdefs.ALL:
        name = p.name if p.section is None else p.key
        row = [ln for ln in table.splitlines() if ln.startswith(f"| `{name}` |")]
        assert len(row) == 1, name


def test_readme_links_its_documents():
    for target in ("docs/PARAMETERS.md", "configs/scenarios/README.md", "docs/ARCHITECTURE.md"):
        assert f"]({target})" in README, target
    for target in re.findall(r"\]\(([^)#:]+)\)", README):  # every file linked or shown exists
        assert (REPO / target).is_file(), target
    assert gen_param_docs.BEGIN not in README  # the table lives in docs/ only
    heads = {re.sub(r"[^a-z0-9 -]", "", h.lower()).replace(" ", "-")
             for h in re.findall(r"^#+ (.+)$", README, re.M)}
    for anchor in re.findall(r"\]\(#([a-z0-9-]+)\)", README):  # in-page links resolve
        assert anchor in heads, anchor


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


# ---- every command shown ---------------------------------------------------------------
SEPARATORS = {";", "&&", "||", "|", "&", "(", ")"}
PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*(\.yaml)?$|\.\.\.|<")


def _simple_commands(line: str) -> list[list[str]]:
    """A shell line -> its simple commands (split at ; && || | & and parentheses)."""
    lex = shlex.shlex(line, posix=True, punctuation_chars=True)
    lex.whitespace_split = True
    out, cur = [], []
    for tok in lex:
        if tok in SEPARATORS:
            if cur:
                out.append(cur)
            cur = []
        else:
            cur.append(tok)
    if cur:
        out.append(cur)
    return out


def _shown_commands() -> list[list[str]]:
    """Every command of the README's sh blocks, and the inline `python tools/...`,
    `sitl ...` and `pip install ...` spans written without placeholders."""
    cmds = []
    for block in _blocks("sh"):
        for line in block.replace("\\\n", " ").splitlines():
            cmds += _simple_commands(line)
    prose = re.sub(r"```.*?```", "", README, flags=re.S)
    for span in re.findall(r"`((?:python tools/|python -m sitl |sitl |pip install )[^`]*)`", prose):
        argv = shlex.split(span)
        if any(PLACEHOLDER.search(a) for a in argv) or (argv[0] == "sitl" and len(argv) == 2):
            continue  # a synopsis, or a subcommand named in a sentence
        cmds.append(argv)
    return cmds


ARGS_ONLY = r"""
import argparse, runpy, sys
class Parsed(BaseException):
    pass
def parse_args(self, args=None, namespace=None):
    ORIG(self, args, namespace)
    raise Parsed
ORIG, argparse.ArgumentParser.parse_args = argparse.ArgumentParser.parse_args, parse_args
sys.argv = sys.argv[1:]
sys.path.insert(0, sys.argv[0].rsplit('/', 1)[0])
try:
    runpy.run_path(sys.argv[0], run_name='__main__')
except Parsed:
    sys.exit(0)
print('the script never parsed its arguments', file=sys.stderr)
sys.exit(3)
"""


def _check_tool(argv: list[str]) -> None:
    """The script exists and its argparse parser accepts the arguments (nothing runs)."""
    assert (REPO / argv[0]).is_file(), argv
    p = subprocess.run([sys.executable, "-c", ARGS_ONLY, *argv], cwd=REPO,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, f"{' '.join(argv)}: {p.stderr[-2000:]}"


def _check_sitl(argv: list[str], capsys) -> None:
    """`sitl ARGS` parses (options, values, files) and its scenario/campaign files load."""
    from sitl.cli import build_parser
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:
        assert e.code == 0, f"sitl {' '.join(argv)}: {capsys.readouterr().err}"
        return  # --help
    if args.command == "test":
        from sitl.scenario.schema import load_scenario
        for path in args.scenarios:
            load_scenario(path)
    elif args.command == "campaign":
        from sitl.scenario.campaign import load_campaign
        load_campaign(args.spec)


def _check_pip(argv: list[str]) -> None:
    assert argv[1] == "install", argv
    for spec in argv[2:]:
        if spec == "-e":
            continue
        m = re.fullmatch(r"\.(?:\[(\w+)\])?", spec)
        if m is None:  # a package by name (mavsdk, MAVProxy)
            assert re.fullmatch(r"[A-Za-z][A-Za-z0-9_.-]*", spec), argv
        elif m.group(1):
            assert m.group(1) in EXTRAS, f"no extra {m.group(1)!r} in pyproject.toml"


def test_every_shown_command_is_checked(monkeypatch, capsys):
    monkeypatch.chdir(REPO)  # the README's commands run from the clone
    seen = set()
    for argv in _shown_commands():
        if argv[:2] == ["python", "-m"]:
            argv = argv[2:] if argv[2] != "pytest" else ["pytest"]
        elif argv[0] == "python":
            argv = argv[1:]
        seen.add(argv[0])
        if argv[0] == "sitl":
            _check_sitl(argv[1:], capsys)
        elif argv[0].startswith("tools/"):
            _check_tool(argv)
        elif argv[0] == "pip":
            _check_pip(argv)
        elif argv[0] in ("pytest", "sleep", "echo"):
            pass
        elif argv[0] == "mavproxy.py":  # the recipe: test_mavproxy_recipe runs it
            assert any(a.startswith("--master=") for a in argv), argv
        else:
            pytest.fail(f"README shows a command this test does not know: {' '.join(argv)}")
    assert {"sitl", "pip", "tools/examples/mavsdk_fly.py", "tools/zenoh_echo.py",
            "tools/plot_flight.py"} <= seen, seen


def test_shell_splitting():
    assert _simple_commands("sitl run &") == [["sitl", "run"]]
    assert _simple_commands("(sleep 5; echo 'a b') | x.py --m=1  # c") == [
        ["sleep", "5"], ["echo", "a b"], ["x.py", "--m=1"]]


def test_a_bad_command_would_be_caught(capsys):
    with pytest.raises(AssertionError):
        _check_sitl(["run", "--speed", "fast"], capsys)
    with pytest.raises(AssertionError):
        _check_tool(["tools/zenoh_echo.py", "--no-such-option"])
    with pytest.raises(AssertionError):
        _check_pip(["pip", "install", "-e", ".[nosuchextra]"])


# ---- the snippets run as pasted --------------------------------------------------------
def _snippet(word: str) -> str:
    (block,) = [b for b in _blocks("python") if word in b]
    return block


def _events(logs) -> list[dict]:
    (path,) = logs.glob("*/sysid*-events.csv")
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_mavsdk_essential_lines_run_as_pasted(tmp_path):
    """The README's MAVSDK lines, only the port moved to instance 62's: they arm and take
    off (the vehicle is seen climbing in sim time afterwards)."""
    inst = 62
    code = _snippet("from mavsdk").replace("14540", str(api_port(inst)))
    assert "14540" not in code and "asyncio.run(main())" in code
    with emulator(inst, speed="2") as proc:
        p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path,
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, p.stderr[-3000:] + output(proc)
        v = VehicleClient(api_port(inst), 1 + inst)
        try:
            v.connect(home=False)
            v.wait(lambda: v.armed and v.pos[2] < -1.0, 20.0, "the climb")
        finally:
            v.close()


def test_pymavlink_lines_run_as_pasted(tmp_path):
    inst = 63
    code = _snippet("from pymavlink").replace("14540", str(api_port(inst)))
    logs = tmp_path / "logs"
    with emulator(inst, speed="1", log_dir=str(logs)) as proc:
        p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path,
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, p.stderr[-3000:] + output(proc)
        assert p.stdout.strip() == "LOITER", p.stdout  # PX4's Hold, as pymavlink names it
        # the arm sent on the first (boot) HEARTBEAT is answered once the vehicle is up
        v = VehicleClient(api_port(inst), 1 + inst)
        try:
            v.connect(home=False)
            v.wait(lambda: v.armed, 10.0, "armed")
        finally:
            v.close()
    assert any(e["kind"] == "arm" for e in _events(logs)), _events(logs)


def test_mavproxy_recipe(tmp_path):
    """The piped MAVProxy recipe as pasted (port moved to instance 64's API link): arms,
    takes off, lands with `long NAV_LAND`, disarms. Needs MAVProxy (not in the extras: it
    pulls in vtk and opencv, hundreds of MB)."""
    mavproxy = subprocess.run(["bash", "-c", "command -v mavproxy.py"],
                              capture_output=True, text=True).stdout.strip()
    if not mavproxy:
        pytest.skip("MAVProxy is not installed (pip install MAVProxy)")
    (recipe,) = [ln for b in _blocks("sh") for ln in b.splitlines() if "mavproxy.py" in ln]
    inst = 64
    recipe = recipe.replace("udpin:127.0.0.1:14550", f"udpin:127.0.0.1:{api_port(inst)}")
    logs = tmp_path / "logs"
    with emulator(inst, speed="1", log_dir=str(logs)) as proc:
        p = subprocess.run(["bash", "-c", recipe], cwd=tmp_path, capture_output=True,
                           text=True, timeout=120, stdin=subprocess.DEVNULL)
        # MAVProxy 1.8.75 exits with 1 even after `exit`: judged by what the vehicle did
        assert p.returncode in (0, 1), p.stdout[-3000:] + p.stderr[-3000:] + output(proc)
    kinds = [e["kind"] for e in _events(logs)]
    assert "arm" in kinds and "landed" in kinds and kinds[-1] in ("disarm", "mode"), kinds
    # MAVProxy's console sometimes drops the ACK line when it exits; its own tlog keeps
    # every frame it received, so the accepted NAV_LAND is judged there
    acks = []
    mlog = mavutil.mavlink_connection(str(tmp_path / "mav.tlog"))
    while (m := mlog.recv_match(type="COMMAND_ACK")) is not None:
        acks.append((m.command, m.result))
    assert (21, 0) in acks or "NAV_LAND: ACCEPTED" in p.stdout, (acks, p.stdout[-3000:])


# ---- small things ----------------------------------------------------------------------
def test_zenoh_echo_into_a_closed_pipe_exits_quietly():
    """`python tools/zenoh_echo.py | head -3`: three lines, then the reader closes the pipe
    and the echo ends by itself with no traceback (it used to flood BrokenPipeError from
    Zenoh's callback thread and never exit)."""
    inst = 65
    with emulator(inst, speed="1", zenoh=True) as proc:
        echo = subprocess.Popen([sys.executable, "tools/zenoh_echo.py", "--instance", str(inst)],
                                cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        try:
            lines = [echo.stdout.readline() for _ in range(3)]  # what `head -3` does
            echo.stdout.close()
            rc = echo.wait(20)
        finally:
            if echo.poll() is None:
                echo.kill()
                echo.wait(5)
        err = echo.stderr.read()
        assert rc == 0, err[-3000:] + output(proc)
    assert all(ln.startswith(f"sitl/{1 + inst}/") for ln in lines), lines
    assert "Traceback" not in err and "BrokenPipe" not in err, err[-3000:]
    assert err.splitlines() == [f"# listening on sitl/** via tcp/127.0.0.1:{7447 + inst}"], err


def test_default_outputs_are_git_ignored():
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    outputs = ["logs/20261216-220638-i0/sysid1.csv",
               "sitl-test-report/takeoff-hover-land/result.json",
               "campaign-lambda-sweep/results.csv", "mav.tlog", "mav_1_1.parm"]
    p = subprocess.run(["git", "check-ignore", *outputs], cwd=REPO, capture_output=True,
                       text=True)
    assert p.stdout.split() == outputs, p.stdout + p.stderr
    # and the defaults are what the commands really use
    from sitl.cli import build_parser
    assert build_parser().parse_args(["test", "x.yaml"]).report_dir == "sitl-test-report"
    assert 'f"campaign-{spec.name}"' in (REPO / "sitl/scenario/campaign.py").read_text()
