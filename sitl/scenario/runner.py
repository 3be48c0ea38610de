"""Run one scenario end to end: take a free instance number, start the emulator as a child
process (``python -m sitl run --instance N --speed X --log-dir D --no-zenoh --config F``),
drive it over MAVLink with pymavlink, stop it, and judge the expectations from the
ground-truth CSV it wrote (telemetry when there is none).

Instances come from a pool (default 18-27); a lock file per instance keeps parallel runs
(campaign workers, several `sitl test` processes, Dask workers on this host) apart.
"""
from __future__ import annotations

import json
import math
import re
import shutil
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from sitl.config import DEFAULT_CONFIG, deep_merge, read_yaml
from sitl.scenario.expect import (Check, Metrics, RunRecord, Trace, compute_metrics, evaluate,
                                  find_truth_csv, trace_from_telemetry, trace_from_truth_csv)
from sitl.scenario.launch import (INSTANCE_POOL, ForkedEmulator, child_cpu,
                                  claim_instance, spawn_emulator, stop_emulator)
from sitl.scenario.schema import Scenario

START_TIMEOUT = 60.0  # [s wall] for the emulator's first heartbeat (2 cores may be busy)
#: [s sim] lockstep grant: how long the vehicle runs between two looks of the timeline (an
#: `on` event acts at most this late, always the same; `at` times are hit exactly)
LOCKSTEP_STEP_S = 0.05


@dataclass
class ScenarioResult:
    name: str
    path: str
    passed: bool
    checks: list[Check] = field(default_factory=list)
    error: str | None = None          # could not run / timeline broke off
    metrics: Metrics = field(default_factory=Metrics)
    record: RunRecord | None = None
    trace: Trace | None = None
    sim_time: float = 0.0             # [s sim]
    wall_time: float = 0.0            # [s]
    startup_time: float = 0.0         # [s wall] spawn -> first heartbeat
    emulator_cpu: float | None = None # [s] user+sys CPU of the emulator process
    client_cpu: float = 0.0           # [s] CPU of this process for the run (client, judging)
    instance: int = -1
    out_dir: str | None = None

    @property
    def failures(self) -> list[str]:
        out = [f"timeline: {self.error}"] if self.error else []
        return out + [c.line() for c in self.checks if not c.ok]

    def line(self) -> str:
        """One line: verdict, name, each failed expectation (measured vs limit), times."""
        head = f"{'PASS' if self.passed else 'FAIL'} {self.name}"
        tail = f"  ({self.sim_time:.1f} s sim, {self.wall_time:.1f} s wall)"
        return head + ("" if self.passed else ": " + "; ".join(self.failures)) + tail


def _config_param(sc: Scenario, name: str, default: float) -> float:
    """A MAVLink parameter's boot value in this scenario's vehicle config."""
    try:
        from sitl.config import load_config
        return float(load_config(sc.config_path, sc.overrides).params.get(name, default))
    except Exception:  # noqa: BLE001 - validated before; the default is a fine fallback
        return default


def write_vehicle_config(sc: Scenario, path: Path, extra: dict | None = None) -> Path:
    """The vehicle config the emulator gets: the scenario's base config with its overrides
    (and the runner's own ``extra``) merged in."""
    base = Path(sc.config_path) if sc.config_path else DEFAULT_CONFIG
    data = read_yaml(base) if base.is_file() else {}
    data = deep_merge(data, sc.overrides)
    if extra:
        data = deep_merge(data, extra)
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)   # libyaml's when there
    path.write_text(yaml.dump(data, Dumper=dumper, sort_keys=False))
    return path


def _abort_reason() -> str | None:
    from sitl.scenario.executors import stop_requested
    return "stopped: the campaign was interrupted" if stop_requested() else None


def run_scenario(sc: Scenario, speed: str = "max", out_dir: str | Path | None = None,
                 pool=INSTANCE_POOL, plot: bool = True, keep_logs: bool = True,
                 config_extra: dict | None = None, launcher: str = "spawn",
                 lockstep: bool = True) -> ScenarioResult:
    """Run ``sc`` against a fresh emulator; never raises for a failing vehicle (the result
    says what went wrong). ``out_dir`` receives the logs, telemetry, plot and result.json.
    ``launcher``: "spawn" runs ``python -m sitl run`` (default); "fork" runs the same CLI
    in a forked child (`ForkedEmulator`; campaign workers). ``lockstep`` (default): the
    emulator runs ``--lockstep`` and the client grants its sim time (`Link.enable_lockstep`),
    so every step acts at an exact sim time and a run is the same at any ``speed``."""
    from sitl.client import api_port
    from sitl.scenario.client import LinkError, VehicleClient
    from sitl.scenario.timeline import Timeline, TimelineError

    t_wall0 = time.monotonic()
    cpu0 = time.process_time()
    if not lockstep and sc.max_speed is not None and \
            (speed == "max" or float(speed) > sc.max_speed):
        # A step that must follow another within a fraction of a second (sim) cannot rely
        # on the client's wall-time latency times a large speed factor.
        speed = f"{sc.max_speed:g}"
    res = ScenarioResult(name=sc.name, path=sc.path, passed=False)
    work = Path(tempfile.mkdtemp(prefix="sitl-scn-"))
    out = Path(out_dir) if out_dir is not None else None
    rec = RunRecord(name=sc.name)
    rec.crash_speed = _config_param(sc, "SIM_CRASH_SPD", rec.crash_speed)
    client = None
    try:
        with claim_instance(pool) as inst:
            res.instance = inst
            cfg = write_vehicle_config(sc, work / "vehicle.yaml", config_extra)
            argv = ["run", "--instance", str(inst), "--speed", str(speed), "--log-dir",
                    str(work / "logs"), "--no-zenoh", "--config", str(cfg),
                    "--state-dir", str(work / "state")]  # no saved params: reproducible
            if lockstep:
                argv.append("--lockstep")
            # Bind our port before the vehicle starts so its first packets are not lost.
            client = VehicleClient(api_port(inst), sysid=1 + inst)
            if lockstep:
                client.enable_lockstep(LOCKSTEP_STEP_S)
            so_path, se_path = work / "emulator-stdout.txt", work / "emulator-stderr.txt"
            with open(so_path, "wb") as so, open(se_path, "wb") as se:
                if launcher == "fork":
                    proc = ForkedEmulator(argv, so_path, se_path, (client.sock.fileno(),))
                else:
                    proc = spawn_emulator(argv, so, se)
                client.watch(alive=lambda: proc.poll() is None, abort=_abort_reason)
                try:
                    try:
                        client.connect(timeout_real=START_TIMEOUT)
                        res.startup_time = time.monotonic() - t_wall0
                        client.set_rates(sc.telemetry_hz)
                        tl = Timeline(client, sc, rec)
                        tl.run()
                    except (TimelineError, LinkError) as e:
                        rec.timeline_error = str(e)
                        if proc.poll() is not None:
                            rec.timeline_error += f" (emulator exited with {proc.returncode}: " \
                                                  f"{_tail(work / 'emulator-stderr.txt')})"
                    client.pump()
                    rec.end_t = client.t
                    rec.armed_at_end = client.armed
                    rec.home_ne = client.home_ned[:2]
                    rec.photos = client.photos       # CAMERA_IMAGE_CAPTURED heard
                    rec.landed_at_end = client.landed_after_air or client.landed_state == 1
                    if client.crashed_t is not None:
                        rec.crash_reported_t = client.crashed_t
                finally:
                    stop_emulator(proc)
                    res.emulator_cpu = child_cpu(proc)
    except Exception as e:  # noqa: BLE001 - a broken run is a failed scenario, not a crash
        rec.timeline_error = f"{type(e).__name__}: {e}"
    finally:
        if client is not None:
            client.close()
    res.record = rec
    if rec.timeline_error:
        hint = _emulator_error(work / "emulator-stderr.txt")
        if hint:
            rec.timeline_error += f" [emulator: {hint}]"
    res.error = rec.timeline_error
    truth = find_truth_csv(work / "logs")
    tr = trace_from_truth_csv(truth) if truth else None
    if truth is not None:
        t_crash = _crash_event(truth.with_name(truth.stem + "-events.csv"), rec.end_t)
        if t_crash is not None:
            rec.crash_reported_t = t_crash
    if tr is None and client is not None:
        tr = trace_from_telemetry(client.tel.pos, client.tel.att)
    if tr is not None and len(tr):
        tr = _clip(tr, rec.end_t)
        onset = None if truth is None else _fault_event(
            truth.with_name(truth.stem + "-events.csv"), rec.fault_t)
        if onset is not None:
            rec.fault_t = onset    # the step the model applied it (exact in lockstep)
        else:
            _refine_fault_time(rec, tr)
        res.trace = tr
        res.metrics = compute_metrics(rec, tr)
        res.checks = evaluate(sc.expect, rec, tr, res.metrics)
    res.sim_time = rec.end_t
    res.passed = res.error is None and bool(res.trace) and all(c.ok for c in res.checks)
    if res.trace is None and res.error is None:
        res.error = "no trajectory recorded"
    res.wall_time = time.monotonic() - t_wall0
    res.client_cpu = time.process_time() - cpu0
    if out is not None:
        _save(res, sc, work, out, client, plot, keep_logs)
    shutil.rmtree(work, ignore_errors=True)  # emptied by _save, or not wanted
    return res


def _refine_fault_time(rec: RunRecord, tr: Trace) -> None:
    """The client knows when it sent the fault (an earlier bound); the truth log's lambda
    columns show when the model applied it: use that when it is there."""
    if rec.fault_t is None or not tr.lam:
        return
    i0 = tr.index_at(rec.fault_t - 1e-9)
    if i0 == 0 or i0 >= len(tr):
        return
    before = tr.lam[i0 - 1]
    for i in range(i0, min(len(tr), tr.index_at(rec.fault_t + 5.0))):
        if tr.lam[i] != before:
            rec.fault_t = tr.t[i]
            return


def _clip(tr: Trace, t_end: float) -> Trace:
    """Drop truth samples after the runner stopped judging (the emulator runs on until
    SIGTERM arrives)."""
    if t_end <= 0:
        return tr
    k = tr.index_at(t_end + 1e-9)
    if k >= len(tr):
        return tr
    for name in ("t", "n", "e", "d", "vd", "roll", "pitch", "yaw", "on_ground", "lam", "td"):
        col = getattr(tr, name)
        if col:
            setattr(tr, name, col[:k])
    return tr


def _emulator_error(p: Path) -> str:
    """The last exception line the emulator logged, if any (helps tell an emulator bug
    from a vehicle that could not do what the scenario asked)."""
    try:
        lines = p.read_text(errors="replace").splitlines()
    except OSError:
        return ""
    errs = [ln.strip() for ln in lines if "Error:" in ln or "Exception:" in ln]
    return errs[-1][:200] if errs else ""


def _crash_event(path: Path, t_end: float) -> float | None:
    """Sim time of the first ``crash`` event in the emulator's events CSV (by header)."""
    import csv
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if row.get("kind") == "crash":
                    t = float(row.get("t_s", "nan"))
                    return t if t <= t_end + 1e-6 or t_end <= 0 else None
    except (OSError, ValueError):
        pass
    return None


def _fault_event(path: Path, sent_t: float | None) -> float | None:
    """Sim time of the first ``fault`` event (a lambda set, a failure injected) at or
    after the client sent the fault at ``sent_t`` [s], from the events CSV; None without."""
    import csv
    if sent_t is None:
        return None
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if row.get("kind") == "fault":
                    t = float(row.get("t_s", "nan"))
                    if sent_t - 1e-9 <= t <= sent_t + 5.0:
                        return t
    except (OSError, ValueError):
        pass
    return None


def _tail(p: Path, n: int = 300) -> str:
    try:
        return p.read_text(errors="replace")[-n:].strip().replace("\n", " | ")
    except OSError:
        return ""


def _save(res: ScenarioResult, sc: Scenario, work: Path, out: Path, client, plot: bool,
          keep_logs: bool = True) -> None:
    out.mkdir(parents=True, exist_ok=True)
    res.out_dir = str(out)
    if res.trace is not None and keep_logs:
        res.trace.source = res.trace.source.replace(str(work), str(out))
    for p in work.iterdir() if keep_logs else ():
        dst = out / p.name
        if dst.exists():
            shutil.rmtree(dst, ignore_errors=True) if dst.is_dir() else dst.unlink()
        shutil.move(str(p), dst)
    if client is not None:
        with open(out / "telemetry.csv", "w") as f:
            f.write("t_s,n,e,d,vn,ve,vd\n")
            for row in client.tel.pos:
                f.write(",".join(f"{x:.4f}" for x in row) + "\n")
        with open(out / "client-events.csv", "w") as f:
            f.write("t_s,kind,text\n")
            for t, k, txt in client.tel.events:
                f.write(f"{t:.3f},{k},\"{txt.replace(chr(34), chr(39))}\"\n")
    rec = res.record
    summary = {
        "name": res.name, "file": res.path, "passed": res.passed, "error": res.error,
        "instance": res.instance, "sim_time_s": res.sim_time, "wall_time_s": res.wall_time,
        "startup_time_s": res.startup_time, "emulator_cpu_s": res.emulator_cpu,
        "client_cpu_s": res.client_cpu,
        "checks": [asdict(c) for c in res.checks],
        "metrics": {k: (None if isinstance(v, float) and math.isnan(v) else v)
                    for k, v in asdict(res.metrics).items()},
        "actions": rec.actions if rec else [],
        "trace_source": res.trace.source if res.trace else None,
    }
    (out / "result.json").write_text(json.dumps(summary, indent=1, default=str))
    if plot and res.trace is not None:
        try:
            from sitl.scenario.report import plot_run
            plot_run(res, out / f"{res.name}.png")
        except Exception as e:  # noqa: BLE001 - a plot must not turn a pass into a crash
            (out / "plot-error.txt").write_text(f"{type(e).__name__}: {e}\n")
            print(f"{res.name}: no plot ({type(e).__name__}: {' '.join(str(e).split())}); "
                  f"see {out / 'plot-error.txt'}", file=sys.stderr, flush=True)


def main_test(args) -> int:
    """`sitl test`: 0 if every scenario passed, 1 if any failed, 2 if a file is invalid."""
    from sitl.scenario.schema import ScenarioError, load_scenario

    scenarios = []
    for p in args.scenarios:
        try:
            scenarios.append(load_scenario(p))
        except ScenarioError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    plot = not args.no_plot
    if plot:
        from sitl.scenario.extras import missing
        why = missing("matplotlib")
        if why:  # the verdicts do not need it: say so once, then run without plots
            print(f"sitl test: note: no PNG plots: {why}", file=sys.stderr, flush=True)
            plot = False
    from sitl.run import check_out_dir
    err = check_out_dir(args.report_dir, "--report-dir")
    if err:
        print(f"sitl test: error: {err}", file=sys.stderr)
        return 2
    names = [s.name for s in scenarios]
    dup = {n for n in names if names.count(n) > 1}
    report_dir = Path(args.report_dir)
    pool = INSTANCE_POOL
    if args.instance is not None:
        pool = tuple(range(args.instance, args.instance + max(1, args.jobs)))
    results: list[ScenarioResult] = []

    def one(k_sc):
        k, sc = k_sc
        sub = re.sub(r"[^A-Za-z0-9._-]+", "_", sc.name if sc.name not in dup else f"{sc.name}-{k}")
        return run_scenario(sc, speed=args.speed, out_dir=report_dir / sub, pool=pool,
                            plot=plot, lockstep=not getattr(args, "no_lockstep", False))

    if args.jobs > 1:
        from concurrent.futures import ThreadPoolExecutor  # each run is a child process
        with ThreadPoolExecutor(args.jobs) as ex:
            for r in ex.map(one, enumerate(scenarios)):
                print(r.line(), flush=True)
                results.append(r)
    else:
        for item in enumerate(scenarios):
            r = one(item)
            print(r.line(), flush=True)
            results.append(r)
    failed = sum(not r.passed for r in results)
    print(f"{len(results) - failed} passed, {failed} failed")
    what = "result.json, logs" + ("" if args.no_plot else ", plot")
    where = f"report: {report_dir}/ (a folder per scenario: {what})"
    if args.junit:
        from sitl.scenario.report import write_junit
        write_junit(results, args.junit)
        where += f", JUnit XML: {args.junit}"
    print(where)
    return 1 if failed else 0
