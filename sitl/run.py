"""``sitl run``: its arguments, their checks, and the run itself (an `App` until Ctrl-C,
SIGTERM or --duration). Both the command line (sitl/cli.py) and a scenario's forked
emulator (sitl/scenario/launch.py) start the emulator through `main` here, so the
scenario layer never imports the top-level CLI.

Usage errors and invalid configs print one line naming what is wrong and exit with code 2;
run-time failures (a port in use) exit with 1; a clean stop exits with 0. Heavy modules
(pymavlink, zenoh) load only once the run needs them.
"""
from __future__ import annotations

import argparse
import errno
import re
import sys

from sitl import EARLY_SIGNALS, catch_early_signals

EXIT_RUNTIME = 1
MAX_SYSID = 250  # MAV_SYS_ID's range is 1..250 (255 is a GCS's own default)


def _port_plan() -> tuple[int, int, int, int]:
    """The two links of instance i, from their declared defaults (sitl/paramdefs/mavlink.py,
    MAVLINK.md): GCS 18570+i -> 14550, API 14580+i -> 14540+i."""
    from sitl.paramdefs.mavlink import PARAMS
    d = {p.name: p.default for p in PARAMS}
    return d["gcs_local_base"], d["gcs_remote_port"], d["api_local_base"], d["api_remote_base"]


GCS_LOCAL, GCS_REMOTE, API_LOCAL, API_REMOTE = _port_plan()
WEB = 8080    # the fault console listens on 8080+i (sitl.web.server.PORT_BASE; imports aiohttp)
ZENOH = 7447  # Zenoh listens on 7447+i (sitl.telemetry.zenoh_bridge.ZENOH_PORT_BASE; that
#               module imports zenoh, which `sitl run --no-zenoh` must not pay for)


from sitl.run_args import (  # noqa: F401 (re-exported)
    EXIT_USAGE, Parser, speed_arg, _int_at_least, nonneg_int, pos_int, _home, _duration, _megabytes)


def add_run_parser(sub) -> None:
    p = sub.add_parser(
        "run", help="run the emulator (one or more vehicles) until Ctrl-C",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run simulated PX4-flavoured quadrotors that QGroundControl, MAVSDK and\n"
                    "pymavlink fly over MAVLink/UDP on 127.0.0.1, with telemetry on Zenoh and\n"
                    "a flight log per run.",
        epilog=f"Ports of instance i (sysid 1+i):\n"
               f"  GCS link  udp 127.0.0.1:{GCS_LOCAL}+i -> 127.0.0.1:{GCS_REMOTE} (QGroundControl)\n"
               f"  API link  udp 127.0.0.1:{API_LOCAL}+i -> 127.0.0.1:{API_REMOTE}+i "
               f"(MAVSDK, pymavlink)\n"
               f"  Zenoh     peer listening on tcp/127.0.0.1:{ZENOH}+i, keys sitl/<sysid>/*\n"
               "Stop with Ctrl-C or SIGTERM (logs are flushed, ports freed).")
    p.add_argument("--config", metavar="FILE", default=None,
                   help="vehicle config YAML (default: configs/default.yaml)")
    p.add_argument("--speed", type=speed_arg, default=1.0, metavar="X|max",
                   help="sim time / wall time factor, or 'max' for as fast as possible "
                        "(default 1; all timing is sim time, so results do not depend on it)")
    p.add_argument("--instance", type=nonneg_int, default=0, metavar="N",
                   help="instance number: offsets the ports by N and sets sysid 1+N, 0..249 "
                        "(MAV_SYS_ID 1..250) (default 0)")
    p.add_argument("--count", type=pos_int, default=1, metavar="N",
                   help="run N vehicles in this process: instances N0..N0+N-1 (N0 = --instance), "
                        "each with its own links and sysid, placed a few metres apart (default 1)")
    p.add_argument("--home", type=_home, default=None, metavar="LAT,LON,ALT",
                   help="home position: latitude [deg], longitude [deg], altitude AMSL [m] "
                        "(default: the config's home)")
    p.add_argument("--log-dir", metavar="DIR", default="logs",
                   help="each run writes a folder DIR/<date>-i<instance>/ with a .tlog, a "
                        "ground-truth CSV and a ULog per flight per vehicle (default: ./logs)")
    p.add_argument("--no-log", action="store_true", help="write no flight logs")
    p.add_argument("--log-max-mb", type=_megabytes, default=None, metavar="N",
                   help="cap this run's logs at N MB in all (then they stop, with one line; "
                        "the vehicle flies on); 0 = no cap (default: the config's log.max_mb)")
    p.add_argument("--no-zenoh", action="store_true", help="do not publish telemetry on Zenoh")
    p.add_argument("--zenoh-config", metavar="FILE", default=None,
                   help="Zenoh config file (JSON5) used as is instead of the loopback-only "
                        "default peer on tcp/127.0.0.1:7447+instance")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N",
                   help="random seed (vehicle k of --count gets N+k) (default 0)")
    p.add_argument("--duration", type=_duration, default=None, metavar="SEC",
                   help="stop after SEC seconds of sim time (default: run until stopped)")
    p.add_argument("--state-dir", metavar="DIR", default=None,
                   help="parameters changed over MAVLink are saved in DIR/instance-<N>/ and "
                        "loaded at the next start (default: $SITL_STATE_DIR, else "
                        "~/.local/state/sitl)")
    p.add_argument("--wipe-params", action="store_true",
                   help="delete the saved parameters of these instances first: start on the "
                        "config's values")
    p.add_argument("--signing-key", metavar="FILE", default=None,
                   help="MAVLink 2 signing: 32-byte secret (raw, or 64 hex digits); all frames "
                        "sent are signed, unsigned commands and writes are refused")
    p.add_argument("--web", action="store_true",
                   help=f"serve the fault console in the browser on 127.0.0.1:{WEB}+instance "
                        "(config web.port), at the URL with its access token printed at start "
                        "(config web.enabled; needs the web extra: pip install 'sitl[web]')")
    p.add_argument("--lockstep", action="store_true",
                   help="sim time advances only as far as a client grants it (MAVLink "
                        "MAV_CMD_USER_1 or Zenoh sitl/<sysid>/lockstep/grant; docs/lockstep.md)")
    p.set_defaults(func=cmd_run)


def main(argv: list[str] | None = None) -> int:
    """``sitl run ...`` from an argv that starts with "run" (as `python -m sitl` takes it)."""
    catch_early_signals()
    ap = Parser(prog="sitl")
    add_run_parser(ap.add_subparsers(dest="command", metavar="COMMAND", required=True))
    args = ap.parse_args(argv)
    return args.func(args)


def check_run_args(args: argparse.Namespace):
    """Load and check everything ``sitl run`` needs; return (config, None) or (None, reason)."""
    from sitl.config import ConfigError, load_config

    last = args.instance + args.count - 1
    if 1 + last > MAX_SYSID:
        if args.count == 1:
            return None, (f"--instance {args.instance}: sysid {1 + last} is outside MAV_SYS_ID's "
                          f"1..{MAX_SYSID} (use --instance 0..{MAX_SYSID - 1})")
        return None, (f"--instance {args.instance} --count {args.count}: the last vehicle would "
                      f"get sysid {1 + last}, outside MAV_SYS_ID's 1..{MAX_SYSID} (use at most "
                      f"--instance {MAX_SYSID - args.count} with --count {args.count})")
    overrides = None
    if args.home is not None:
        lat, lon, alt = args.home
        overrides = {"home": {"home_lat": lat, "home_lon": lon, "home_alt": alt}}
    try:
        cfg = load_config(args.config, overrides)
    except ConfigError as e:
        if args.home is not None and e.key.startswith("home."):
            return None, f"--home: {e.key}: {e.reason}"
        return None, f"config {e}"
    from sitl.model.airframe import Airframe
    try:  # cross-entry checks before any port opens; what merely cannot fly is a warning
        af = Airframe.from_config(cfg)
    except ConfigError as e:
        return None, f"config {e}"
    for key, reason in af.warnings():
        print(f"sitl run: warning: config {cfg.path}: {key}: {reason}", file=sys.stderr)
    args.signing_key_bytes = None
    if getattr(args, "signing_key", None) is not None:
        from sitl.mavlink.signing import SigningKeyError, load_key
        try:
            args.signing_key_bytes = load_key(args.signing_key)
        except SigningKeyError as e:
            return None, f"--signing-key {e}"
    if args.zenoh_config is not None and not args.no_zenoh:
        from pathlib import Path
        if not Path(args.zenoh_config).is_file():
            return None, f"--zenoh-config {args.zenoh_config}: no such file"
        from sitl.telemetry.zenoh_bridge import load_config as load_zenoh_config
        try:
            load_zenoh_config(args.zenoh_config)
        except ValueError as e:
            return None, f"--zenoh-config {' '.join(str(e).split())}"
    args.web_port = None
    if getattr(args, "web", False) or cfg["web.enabled"]:
        try:
            import aiohttp  # noqa: F401
        except ImportError:
            return None, ("--web needs aiohttp, the web extra: pip install 'sitl[web]' "
                          "(or run without --web / web.enabled)")
        args.web_port = cfg["web.port"] or WEB + args.instance
    if not args.no_log:  # last: a run refused for another reason creates no folder
        err = check_out_dir(args.log_dir, "--log-dir", "choose a writable folder, or --no-log")
        if err:
            return None, err
    return cfg, None


def check_out_dir(path, option: str, way_out: str = "choose a writable folder") -> str | None:
    """None when ``path`` is (or could be made) a writable folder, else the error line
    naming ``option`` (also for `sitl test --report-dir`, `sitl campaign --out`). Creates
    the folder (the command would create it anyway)."""
    import os
    from pathlib import Path

    d = Path(path)
    why = None
    try:
        d.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        why = "not a folder"
    except OSError as e:
        why = e.strerror or str(e)
    if why is None and not os.access(d, os.W_OK | os.X_OK):
        why = "not writable"
    if why is None:
        return None
    return f"{option} {path}: {why} ({way_out})"


def _ports_free(instance: int, zenoh: bool) -> bool:
    """True when the UDP ports (and the Zenoh TCP port) of ``instance`` can be bound now."""
    import socket

    ports = [(socket.SOCK_DGRAM, GCS_LOCAL + instance), (socket.SOCK_DGRAM, API_LOCAL + instance)]
    if zenoh:
        ports.append((socket.SOCK_STREAM, ZENOH + instance))
    for kind, port in ports:
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return False
    return True


def _other_instance(args: argparse.Namespace) -> str:
    """``--instance N`` with the first N above this run whose ports are all free (10 is
    skipped: its API port is the GCS port), for the port-in-use messages."""
    n = args.instance + args.count
    for _ in range(50):
        span = range(n, n + args.count)
        if 1 + span[-1] > MAX_SYSID:
            break
        if 10 not in span and all(_ports_free(i, not args.no_zenoh) for i in span):
            return f"--instance {n}"
        n += 1
    return "another --instance N"


def _zenoh_error(e: Exception, args: argparse.Namespace) -> str:
    """One line for a failed Zenoh session: no Rust source paths; for a port in use, the
    way out (another instance, or no Zenoh)."""
    text = " ".join(re.sub(r"\s+at\s+\S+\.rs:\d+\.?", "", str(e)).split())
    if "Address already in use" in text or "os error 98" in text:
        if args.zenoh_config is not None:
            return (f"Zenoh: an endpoint of --zenoh-config {args.zenoh_config} is in use "
                    "(another Zenoh peer on it?): change the file, or --no-zenoh")
        return (f"Zenoh port tcp/127.0.0.1:{ZENOH + args.instance} is in use (another emulator "
                f"on instance {args.instance}?): use {_other_instance(args)}, or --no-zenoh "
                "to run without telemetry")
    return f"Zenoh: {text} (--no-zenoh runs without telemetry)"


def _port_error(e: OSError, args: argparse.Namespace) -> str:
    """The one line for a MAVLink port that cannot be bound (in use: the way out)."""
    hint = ""
    if e.errno == errno.EADDRINUSE:
        hint = (f" (another emulator on instance {args.instance}?): use "
                f"{_other_instance(args)}")
    return (f"sitl run: error: cannot open the MAVLink ports of instance "
            f"{args.instance}: {e.strerror or e}{hint}")


def _state_dir(args: argparse.Namespace):
    from sitl.persist import default_state_dir
    return args.state_dir if args.state_dir is not None else default_state_dir()


def cmd_run(args: argparse.Namespace) -> int:
    """``sitl run``: validate everything that can be wrong before opening any port."""
    catch_early_signals()
    cfg, err = check_run_args(args)
    if err:
        print(f"sitl run: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    import asyncio

    try:
        return asyncio.run(_run(args, cfg))
    except KeyboardInterrupt:  # a second Ctrl-C during shutdown
        return 130


def _describe(app, args) -> str:
    """What a user needs to connect: per vehicle its links (from the node's link table)."""
    lines = []
    for s in app.slots:
        i, sysid = s.vehicle.instance, s.vehicle.sysid
        links = []
        for link in (s.node.links if s.node is not None else ()):
            sp = link.spec
            dest = f" -> {sp.remote[0]}:{sp.remote[1]}" if sp.remote else " (listening)"
            links.append(f"{sp.name} udp {sp.bind_host}:{sp.local_port}{dest}")
            if sp.name == "api" and sp.remote and sp.remote[1] == GCS_REMOTE:
                lines.append(f"sitl: warning: instance {i} sends its API link to "
                             f"{GCS_REMOTE}, the GCS port (as PX4 SITL would)")
        lines.append(f"sitl: vehicle sysid {sysid} (instance {i}): MAVLink "
                     + (", ".join(links) or "off"))
    if app.bridge is not None:
        where = app.bridge.endpoint or f"as configured in {args.zenoh_config}"
        lines.append(f"sitl: Zenoh peer {where}, keys sitl/<sysid>/{{pose,motors,status,"
                     "faults,events}")
    if app.run_dir is not None:
        lines.append(f"sitl: logs in {app.run_dir}")
    if app.web is not None:
        lines.append(f"sitl: fault console {app.web.url}")
    lines.append(f"sitl: clock {app.clock.describe()}; Ctrl-C to stop")
    return "\n".join(lines)


async def _run(args: argparse.Namespace, cfg) -> int:
    import asyncio
    import signal

    from sitl.app import App
    from sitl.clock import make_clock
    from sitl.config import ConfigError

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    if EARLY_SIGNALS:  # stopped while starting: nothing opened, nothing touched
        print("sitl: stopped before the start", file=sys.stderr, flush=True)
        return 0
    try:
        app = App(cfg, make_clock(args.speed, args.count), instance=args.instance,
                  count=args.count, seed=args.seed, log_dir=None if args.no_log else args.log_dir,
                  zenoh=not args.no_zenoh, zenoh_config=args.zenoh_config,
                  state_dir=_state_dir(args), wipe_params=args.wipe_params,
                  signing_key=args.signing_key_bytes, log_max_mb=args.log_max_mb,
                  web_port=args.web_port, lockstep=args.lockstep)
    except ConfigError as e:  # found while building (e.g. a bad mavlink.links entry)
        print(f"sitl run: error: config {e}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:
        print(_port_error(e, args), file=sys.stderr)
        return EXIT_RUNTIME
    except (ValueError, RuntimeError) as e:
        print(f"sitl run: error: {e}", file=sys.stderr)
        return EXIT_RUNTIME
    except Exception as e:  # zenoh.ZError and the like: one line, not a traceback
        line = (_zenoh_error(e, args) if type(e).__name__ == "ZError"
                else f"{type(e).__name__}: {' '.join(str(e).split())}")
        print(f"sitl run: error: {line}", file=sys.stderr)
        return EXIT_RUNTIME
    try:
        until = None if args.duration is None else int(round(args.duration * 1e6))
        try:
            await app.start()
        except OSError as e:
            web = app.web is not None and all(s.node.started for s in app.slots)
            if not web:
                print(_port_error(e, args), file=sys.stderr)
                return EXIT_RUNTIME
            hint = ""
            if e.errno == errno.EADDRINUSE:
                hint = (f" (another emulator on instance {args.instance}?): use "
                        f"{_other_instance(args)}, or set web.port")
            print(f"sitl run: error: cannot open the console port 127.0.0.1:{args.web_port}: "
                  f"{e.strerror or e}{hint}", file=sys.stderr)
            return EXIT_RUNTIME
        print(_describe(app, args), file=sys.stderr, flush=True)
        reason = await app.run(stop, until_us=until)
    finally:
        await app.aclose()
    rtf = app.sim_s / app.wall_s if app.wall_s > 0 else 0.0
    pacing = ""
    if app.clock.speed is not None:  # how well real time was held, from the clock itself
        pacing = (f"; pacing: {app.clock.late_chunks} of {app.chunks} chunks late, "
                  f"max lag {app.clock.max_lag_s * 1e3:.1f} ms")
    print(f"sitl: {reason}: {app.sim_s:.3f} s sim in {app.wall_s:.3f} s wall "
          f"({rtf:.2f}x){pacing}" + (f"; logs in {app.run_dir}" if app.run_dir else ""),
          file=sys.stderr, flush=True)
    if app.web is not None:
        print(f"sitl: {app.web.summary()}", file=sys.stderr, flush=True)
    return 0
