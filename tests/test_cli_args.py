"""`sitl` command line: bad arguments and configs give one line naming the problem and
exit code 2, before any port is opened; --help documents every option."""
import subprocess
import sys

import pytest

from sitl.cli import main
from tests.emulator import REPO

BAD = [
    (["run", "--speed", "abc"], "--speed"),
    (["run", "--speed", "0"], "--speed"),
    (["run", "--speed", "-2"], "--speed"),
    (["run", "--instance", "-1"], "--instance"),
    (["run", "--instance", "x"], "--instance"),
    (["run", "--count", "0"], "--count"),
    (["run", "--instance", "250", "--count", "10"], "sysid"),
    (["run", "--instance", "254"], "1..250"),            # sysid 255: a GCS's own default
    (["run", "--instance", "249", "--count", "2"], "1..250"),
    (["run", "--log-dir", "/proc/nope"], "--log-dir"),
    (["campaign", "spec.yaml", "--jobs", "0"], "--jobs"),
    (["campaign", "spec.yaml", "--jobs", "-1"], "--jobs"),
    (["campaign", "spec.yaml", "--limit", "0"], "--limit"),
    (["test", "s.yaml", "--jobs", "0"], "--jobs"),
    (["campaign", "spec.yaml", "--instances", "240-255"], "--instances"),   # sysid 256
    (["run", "--home", "47.3,8.5"], "--home"),
    (["run", "--home", "a,b,c"], "--home"),
    (["run", "--home", "95,8.5,400"], "home_lat"),
    (["run", "--seed", "-3"], "--seed"),
    (["run", "--duration", "0"], "--duration"),
    (["run", "--bogus"], "--bogus"),
    (["run", "--config", "/nonexistent/cfg.yaml"], "/nonexistent/cfg.yaml"),
    (["run", "--zenoh-config", "/nonexistent/z.json5"], "/nonexistent/z.json5"),
    (["fly"], "fly"),
]


@pytest.mark.parametrize("argv,names", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_arguments_one_line_exit_2(argv, names, capsys):
    with pytest.raises(SystemExit) as e:
        rc = main(argv)
        raise SystemExit(rc)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert names in err, err


@pytest.mark.parametrize("body,key", [
    ("vehicle:\n  mass: -1\n", "vehicle.mass"),
    ("vehicle:\n  nosuchkey: 1\n", "vehicle.nosuchkey"),
    ("nosection:\n  a: 1\n", "nosection"),
    ("params:\n  SIM_MOT1_LAMBDA: 2.0\n", "SIM_MOT1_LAMBDA"),
    ("vehicle: [1, 2\n", "YAML"),
])
def test_bad_config_names_file_and_key(tmp_path, body, key, capsys):
    f = tmp_path / "bad.yaml"
    f.write_text(body)
    assert main(["run", "--config", str(f), "--no-zenoh", "--no-log"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert str(f) in err and key in err, err


def test_exit_code_of_the_real_command():
    # the console entry point as a user runs it (python -m sitl), not just main()
    p = subprocess.run([sys.executable, "-m", "sitl", "run", "--speed", "fast"], cwd=REPO,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "--speed" in p.stderr


def test_help_lists_every_option(capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for opt in ("--config", "--speed", "--instance", "--count", "--home", "--log-dir",
                "--no-zenoh", "--zenoh-config", "--seed", "--duration", "--no-log",
                "18570", "14550", "14580", "14540", "7447"):
        assert opt in out, opt


def test_subcommands_registered(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for cmd in ("run", "test", "campaign"):
        assert cmd in out


def test_bad_link_table_is_a_config_error(tmp_path, capsys):
    # found only while the MAVLink node is built: still one line and exit 2, no port opened
    f = tmp_path / "links.yaml"
    f.write_text("mavlink:\n  links:\n    - {mode: out, port: 99999}\n")
    rc = main(["run", "--config", str(f), "--instance", "11", "--no-zenoh", "--no-log",
               "--state-dir", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert str(f) in err and "mavlink.links[0].port" in err


def test_bad_zenoh_config_file(tmp_path, capsys):
    f = tmp_path / "z.json5"
    f.write_text('{ mode: "peer", listen: [ }')
    assert main(["run", "--zenoh-config", str(f), "--no-log"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(f) in err, err


def test_highest_instances_that_fit_mav_sys_id(capsys):
    # sysid 1 + instance must stay in MAV_SYS_ID's 1..250, for the last vehicle of --count too
    from sitl.run import Parser, add_run_parser, check_run_args
    ap = Parser(prog="sitl")
    add_run_parser(ap.add_subparsers(dest="command"))
    for argv, ok in ((["--instance", "249"], True), (["--instance", "250"], False),
                     (["--instance", "245", "--count", "5"], True),
                     (["--instance", "245", "--count", "6"], False)):
        cfg, err = check_run_args(ap.parse_args(["run", *argv, "--no-log", "--no-zenoh"]))
        assert (err is None) == ok, (argv, err)
        assert ok or ("--instance" in err and "1..250" in err), err


def test_log_dir_that_is_a_file_names_the_option(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["run", "--log-dir", str(f), "--no-zenoh", "--state-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("sitl run: error: --log-dir") and "not a folder" in err, err
    assert "Errno" not in err and "--no-log" in err, err
