"""Fault campaigns: a base scenario swept over motor(s) x lambda x onset (x any parameter).

Spec (YAML)::

    name: lambda-sweep
    base: ../scenarios/hover_fault_base.yaml   # relative to the spec file
    sweep:
      motors: [1, 2, [1, 2]]          # a motor, or a list of motors faulted together
      lambda: [1.0, 0.8, 0.6]
      onset: [12.0]                   # [s sim from the scenario start] when the lambdas are set
      duration: [0.1, 0.3]            # optional [s sim]: a transient fault, restored by the
                                      # vehicle after this long (default: permanent)
      params: {MPC_Z_VEL_MAX_UP: [2.0, 3.0]}   # optional: any MAVLink parameter (boot value)
    heatmaps: [{x: lambda, y: motors, value: max_alt_err}]   # optional
    recover_threshold: 0.5            # [m]

Each run is the base scenario plus a scheduled step ``{at: onset, lambda: {m: lambda}}``
(with ``duration`` in it when the sweep has durations),
run against its own emulator. Results: one CSV row per run, appended and flushed as each
finishes (so Ctrl-C leaves a valid file and ``--resume`` skips what is there).
"""
from __future__ import annotations

import copy
import csv
import itertools
import math
import os
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from sitl.config import read_yaml
from sitl.run import check_out_dir
from sitl.scenario.extras import missing
from sitl.scenario.report import OUTCOME_CODE, read_rows, summary_table
from sitl.scenario.schema import Scenario, validate_scenario
from sitl.scenario.validate import ScenarioError, Validator

FIELDS = ("run_id", "motors", "lambda", "onset", "duration", "fault_t", "params", "outcome", "passed",
          "max_alt_err", "max_pos_err", "t_recover", "max_tilt", "crashed", "crash_t",
          "touchdown_speed", "final_dist_home", "sim_time", "wall_time", "startup_time", "emulator_cpu", "client_cpu",
          "instance", "worker", "failures")
UNITS = {"max_alt_err": "m", "max_pos_err": "m", "t_recover": "s", "max_tilt": "deg",
         "outcome_code": "0 pass 1 fail 2 error 3 crash"}


@dataclass
class CampaignSpec:
    name: str
    path: str
    base: dict                 # raw base scenario mapping
    base_path: str
    motors: list[tuple[int, ...]]
    lambdas: list[float]
    onsets: list[float]
    params: dict[str, list]
    heatmaps: list[dict]
    recover_threshold: float
    durations: list[float] | None = None   # [s sim] transient faults; None: permanent

    def runs(self) -> list[dict]:
        """The cross product, each run a picklable dict with a stable id."""
        pnames = sorted(self.params)
        out = []
        for motors, lam, onset, dur, *pv in itertools.product(
                self.motors, self.lambdas, self.onsets, self.durations or [0.0],
                *(self.params[p] for p in pnames)):
            pvals = dict(zip(pnames, pv))
            rid = "m{}_l{:g}_t{:g}".format("+".join(map(str, motors)), lam, onset) + (
                f"_d{dur:g}" if self.durations else "") + "".join(
                f"_{k}={v:g}" for k, v in pvals.items())
            out.append({"run_id": rid, "motors": list(motors), "lambda": lam, "onset": onset,
                        "duration": dur, "params": pvals, "base": self.base, "base_path": self.base_path,
                        "recover_threshold": self.recover_threshold})
        return out


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign spec (and its base scenario) before anything runs."""
    path = Path(path)
    v = Validator(str(path))
    try:
        data = read_yaml(path)
    except Exception as e:  # ConfigError: already names the file
        raise ScenarioError(str(path), getattr(e, "key", "(file)"), getattr(e, "reason", str(e))) from None
    v.mapping("(top level)", data, ("name", "description", "base", "sweep", "heatmaps",
                                    "recover_threshold"), ("base", "sweep"))
    if not isinstance(data["base"], str):
        raise v.err("base", "expected a path to a scenario file")
    base_path = (path.parent / data["base"]).resolve()
    base = read_yaml(base_path) if base_path.is_file() else None
    if base is None:
        raise v.err("base", f"file not found: {base_path}")
    validate_scenario(base, base_path)  # the base must be valid on its own
    sw = v.mapping("sweep", data["sweep"], ("motors", "motor", "lambda", "onset", "duration",
                                            "params"), ("lambda", "onset"))
    mk = "motors" if "motors" in sw else "motor"
    raw_m = sw.get(mk, [1])
    if not isinstance(raw_m, list) or not raw_m:
        raise v.err(f"sweep.{mk}", "expected a non-empty list of motors (or lists of motors)")
    motors = [v.motors(f"sweep.{mk}[{i}]", m) for i, m in enumerate(raw_m)]

    def axis(key, raw, lo, hi):
        if not isinstance(raw, list) or not raw:
            raise v.err(key, "expected a non-empty list of numbers")
        return [v.num(f"{key}[{i}]", x, lo, hi) for i, x in enumerate(raw)]

    lambdas = axis("sweep.lambda", sw["lambda"], 0.0, 1.0)
    onsets = axis("sweep.onset", sw["onset"], 0.0, 86400.0)
    durations = axis("sweep.duration", sw["duration"], 0.0, 3600.0) if "duration" in sw else None
    params = {}
    if "params" in sw:
        if not isinstance(sw["params"], dict):
            raise v.err("sweep.params", "expected a mapping {PARAM: [values]}")
        from sitl import paramdefs
        known = {p.name: p for p in paramdefs.MAVLINK}
        for name, vals in sw["params"].items():
            p = known.get(name)
            if p is None:
                raise v.err(f"sweep.params.{name}", "unknown MAVLink parameter")
            xs = axis(f"sweep.params.{name}", vals, None, None)
            for i, x in enumerate(xs):
                try:
                    p.coerce(int(x) if p.kind == "int" and x == int(x) else x)
                except ValueError as e:
                    raise v.err(f"sweep.params.{name}[{i}]", str(e)) from None
            params[name] = xs
    hms = data.get("heatmaps")
    if hms is None:
        hms = [{"x": "lambda", "y": "motors", "value": "max_alt_err"},
               {"x": "lambda", "y": "motors", "value": "outcome_code"}]
    if not isinstance(hms, list):
        raise v.err("heatmaps", "expected a list of {x, y, value}")
    axes = ("motors", "lambda", "onset", *(("duration",) if durations else ()), *params)
    for i, h in enumerate(hms):
        v.mapping(f"heatmaps[{i}]", h, ("x", "y", "value"), ("x", "y", "value"))
        for k in ("x", "y"):
            if h[k] not in axes:
                raise v.err(f"heatmaps[{i}].{k}", f"{h[k]!r} is not a sweep axis ({', '.join(axes)})")
        if h["value"] not in UNITS and h["value"] not in ("touchdown_speed", "final_dist_home"):
            raise v.err(f"heatmaps[{i}].value", f"unknown value {h['value']!r} "
                                                f"(known: {', '.join(UNITS)})")
    rt = v.num("recover_threshold", data.get("recover_threshold", 0.5), 0.0, open_lo=True)
    name = data.get("name", path.stem)
    spec = CampaignSpec(str(name), str(path), base, str(base_path), motors, lambdas, onsets,
                        params, hms, rt, durations)
    build_scenario(spec.runs()[0])  # the derived scenario must be valid too
    return spec


def build_scenario(run: dict) -> Scenario:
    """The base scenario with this run's fault and parameter values."""
    raw = copy.deepcopy(run["base"])
    raw["name"] = f"{raw.get('name', Path(run['base_path']).stem)}-{run['run_id']}"
    # Also for lambda = 1.0: the healthy reference run, judged over the same window.
    fault = {m: run["lambda"] for m in run["motors"]}
    if run.get("duration"):
        fault["duration"] = run["duration"]
    raw["schedule"] = list(raw.get("schedule") or []) + [{"at": run["onset"], "lambda": fault}]
    if run["params"]:
        veh = raw.setdefault("vehicle", {}) or {}
        raw["vehicle"] = veh
        ps = veh.setdefault("params", {}) or {}
        veh["params"] = ps
        from sitl import paramdefs
        for k, x in run["params"].items():
            p = paramdefs.BY_KEY[f"params.{k}"]
            ps[k] = int(x) if p.kind == "int" else x
    return validate_scenario(raw, run["base_path"])


# Lighter emulator settings for campaigns: no GCS link or tlog nobody reads, a lighter
# truth log (only keys the config declares are used, so this never breaks a run). The
# ULog is written only when the run's logs are kept (--keep-runs): judging reads the
# truth and events CSVs alone.
def campaign_config_extra(keep_logs: bool = False) -> dict:
    from sitl import paramdefs
    # 50 Hz truth rows still resolve the altitude transients of a lambda step (>= 0.1 s).
    want = {"mavlink.gcs": False, "log.tlog": False, "log.csv_rate_hz": 50.0}
    if not keep_logs:
        want["params.SDLOG_MODE"] = -1
    extra: dict = {}
    for key, val in want.items():
        if key in paramdefs.BY_KEY:
            sec, name = key.split(".")
            extra.setdefault(sec, {})[name] = val
    return extra


def execute_run(run: dict) -> dict:
    """One campaign run -> one CSV row (a top-level function: executors pickle it). A run
    that breaks becomes an `error` row rather than stopping the campaign."""
    try:
        return _execute_run(run)
    except Exception as e:  # noqa: BLE001
        return {"run_id": run["run_id"], "motors": "+".join(map(str, run["motors"])),
                "lambda": run["lambda"], "onset": run["onset"],
                "duration": run.get("duration", 0.0), "outcome": "error",
                "passed": 0, "crashed": 0, "failures": f"{type(e).__name__}: {e}"[:500]}


def _execute_run(run: dict) -> dict:
    from sitl.scenario.expect import compute_metrics
    from sitl.scenario.runner import INSTANCE_POOL, run_scenario
    sc = build_scenario(run)
    out = run.get("out_dir")
    res = run_scenario(sc, speed=run.get("speed", "max"), out_dir=out,
                       pool=tuple(run.get("pool", INSTANCE_POOL)), plot=False,
                       config_extra=campaign_config_extra(out is not None),
                       launcher=run.get("launcher", "spawn"),
                       lockstep=run.get("lockstep", True))
    met = res.metrics
    if res.trace is not None and res.record is not None:
        met = compute_metrics(res.record, res.trace, run["recover_threshold"])
    outcome = ("crash" if met.crashed else "error" if res.error else
               "pass" if res.passed else "fail")
    row = {"run_id": run["run_id"], "motors": "+".join(map(str, run["motors"])),
           "lambda": run["lambda"], "onset": run["onset"], "duration": run.get("duration", 0.0),
           # actual onset, counted like `onset` from the scenario start
           "fault_t": (res.record.fault_t - res.record.start_t
                       if res.record and res.record.fault_t is not None else math.nan),
           "params": ";".join(f"{k}={v:g}" for k, v in run["params"].items()),
           "outcome": outcome, "passed": int(res.passed),
           "max_alt_err": met.max_alt_err, "max_pos_err": met.max_pos_err,
           "t_recover": met.t_recover, "max_tilt": met.max_tilt, "crashed": int(met.crashed),
           "crash_t": met.crash_t if met.crash_t is not None else math.nan,
           "touchdown_speed": met.touchdown_speed, "final_dist_home": met.final_dist_home,
           "sim_time": res.sim_time, "wall_time": res.wall_time,
           "startup_time": res.startup_time, "instance": res.instance,
           "emulator_cpu": res.emulator_cpu if res.emulator_cpu is not None else math.nan,
           "client_cpu": res.client_cpu,
           "worker": f"{socket.gethostname()}:{os.getpid()}",
           "failures": " | ".join(res.failures)[:500]}
    for k, x in run["params"].items():
        row[f"param:{k}"] = x
    return row


def _fmt(x) -> str:
    if isinstance(x, float):
        return "" if math.isnan(x) else f"{x:.4g}"
    return str(x)


def make_heatmaps(spec: CampaignSpec, rows: list[dict], out: Path) -> list[Path]:
    from sitl.scenario.report import heatmap
    for r in rows:
        r["outcome_code"] = OUTCOME_CODE.get(r["outcome"], 2)
        for k in spec.params:
            r[k] = r.get(f"param:{k}")
    made = []
    for h in spec.heatmaps:
        p = out / f"heatmap_{h['y']}_{h['x']}_{h['value']}.png"
        if heatmap(rows, h["x"], h["y"], h["value"], p, f"{spec.name}: {h['value']}",
                   UNITS.get(h["value"], "")):
            made.append(p)
    return made


def _check_args(args, csv_path: Path) -> str | None:
    """The error line for arguments that cannot work here, before any work; else None."""
    force = getattr(args, "force", False)
    if args.resume and force:
        return "--resume continues the results in the folder, --force replaces them: pick one"
    if not args.resume and not force and csv_path.is_file() and csv_path.stat().st_size > 0:
        return (f"{csv_path} holds the results of an earlier run: --resume to continue it, "
                "--force to replace it, or --out DIR for a new folder")
    if args.cluster:
        why = missing("distributed")
        if why:
            return f"--cluster needs Dask: {why}"
    return check_out_dir(csv_path.parent, "--out")


def _note(what: str, why: str | None) -> bool:
    """Print "note: <what>: <why>" when an extra is missing; True if it is."""
    if why:
        print(f"sitl campaign: note: {what}: {why}", file=sys.stderr, flush=True)
    return why is not None


def main_campaign(args) -> int:
    from sitl.scenario.executors import make_executor
    try:
        spec = load_campaign(args.spec)
    except ScenarioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(args.out or f"campaign-{spec.name}")
    csv_path = out / "results.csv"
    err = _check_args(args, csv_path)
    if err:
        print(f"sitl campaign: error: {err}", file=sys.stderr)
        return 2
    bar_off = args.no_progress or _note("no progress bar", missing("tqdm"))
    maps_off = bool(spec.heatmaps) and _note("no heat maps", missing("matplotlib"))
    out.mkdir(parents=True, exist_ok=True)
    done = {r["run_id"] for r in read_rows(csv_path)} if args.resume else set()
    if not args.resume and csv_path.exists():  # --force, or an empty file
        csv_path.unlink()
    runs = spec.runs()
    if getattr(args, "limit", None):
        runs = runs[:args.limit]
    todo = [r for r in runs if r["run_id"] not in done]
    for r in todo:
        r["speed"] = args.speed
        r["lockstep"] = not getattr(args, "no_lockstep", False)
        if getattr(args, "instances", None):
            r["pool"] = list(args.instances)
        if getattr(args, "keep_runs", False):
            r["out_dir"] = str(out / "runs" / r["run_id"])
    extra_fields = [f"param:{k}" for k in sorted(spec.params)]
    fields = list(FIELDS) + extra_fields
    new_file = not csv_path.exists() or csv_path.stat().st_size == 0
    if not new_file:
        data = csv_path.read_bytes()
        if not data.endswith(b"\n"):  # a row cut off by a kill: drop it before appending
            csv_path.write_bytes(data[:data.rfind(b"\n") + 1])
    if not new_file:  # resuming: append in the file's own column order
        with open(csv_path, newline="") as f:
            fields = next(csv.reader(f), fields) or fields
    launcher = getattr(args, "launcher", None) or ("spawn" if args.cluster else "fork")
    if args.cluster and launcher == "fork":  # Dask workers run threads: fork is unsafe there
        print("note: --launcher fork is not used on a cluster; spawning `python -m sitl run`",
              file=sys.stderr)
        launcher = "spawn"
    for r in todo:
        r["launcher"] = launcher
    if not args.cluster:  # forked workers (and emulators) inherit these imports
        from sitl.scenario.launch import preload
        preload(launcher == "fork", build_scenario(todo[0]) if todo else None)
    ex = make_executor(args.cluster, args.jobs)
    print(f"campaign {spec.name}: {len(runs)} runs, {len(done)} already done, "
          f"{len(todo)} to run on {ex.describe()}", flush=True)
    bar = None
    if not bar_off and todo:
        from tqdm import tqdm
        tqdm.monitor_interval = 0
        bar = tqdm(total=len(todo), unit="run", dynamic_ncols=True)
    t0 = time.monotonic()
    interrupted = False
    n_ok = 0
    with open(csv_path, "a", newline="") as f:
        w = csv.DictWriter(f, fields, extrasaction="ignore")
        if new_file:
            w.writeheader()
            f.flush()
        try:
            for _run, row in ex.imap_unordered(execute_run, todo):
                w.writerow({k: _fmt(row.get(k, "")) for k in fields})
                f.flush()
                os.fsync(f.fileno())
                n_ok += 1
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix_str(f"{row['run_id']}: {row['outcome']}", refresh=False)
        except KeyboardInterrupt:
            interrupted = True
            ex.cancel()
        finally:
            if bar is not None:
                bar.close()
            try:
                ex.close()
            except KeyboardInterrupt:
                pass
    wall = time.monotonic() - t0
    rows = read_rows(csv_path)
    summary = summary_table(rows)
    print(summary)
    (out / "summary.txt").write_text(summary + "\n")  # beside results.csv, as printed
    if n_ok:
        print(f"{n_ok} runs in {wall:.1f} s wall: {60.0 * n_ok / wall:.1f} runs/min")
    for p in [] if maps_off else make_heatmaps(spec, rows, out):
        print(f"heatmap: {p}")
    print(f"results: {csv_path}, summary: {out / 'summary.txt'}")
    if interrupted:
        print("interrupted: the CSV holds the finished runs; rerun with --resume", file=sys.stderr)
        return 130
    return 0
