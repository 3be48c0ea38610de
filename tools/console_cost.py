"""What the fault console costs the emulator: `sitl run --web --duration D` runs,
alternately without and with a headless Chromium tab attached (the tab renders everything
at the console's rate), measuring the emulator process's own CPU time (/proc/<pid>/stat,
from its start-up lines to its exit) and its sim and wall time (its last line). CPU time
per sim second is what the console adds to the simulation at --speed max; CPU per wall
second is its cost at --speed 1. The emulator's own account of the console (frames sent,
CPU spent sampling and sending, from `thread_time`) is printed too.

    python tools/console_cost.py --speed 1 --duration 20
    python tools/console_cost.py --speed max --duration 300

Needs the web extra, playwright and /usr/bin/chromium. Instance 187 (console port 8267).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]
TICK = os.sysconf("SC_CLK_TCK")
WS_READER = """
import asyncio, sys, aiohttp
async def main():
    async with aiohttp.ClientSession() as s:
        async with s.ws_connect(sys.argv[1]) as ws:
            async for _ in ws:
                pass
asyncio.run(main())
"""


def cpu_s(pid: int) -> float | None:
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(f[11]) + int(f[12])) / TICK      # utime + stime


def one_run(browser, a, with_tab: bool) -> dict:
    tmp = tempfile.mkdtemp(prefix="sitl-console-cost-")
    errf = Path(tmp) / "stderr.txt"
    with open(errf, "w") as err:
        wrap = []
        if a.callgrind:   # instructions, not CPU time: deaf to the machine's load
            wrap = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out"]
        proc = subprocess.Popen(wrap + [sys.executable, "-m", "sitl", "run", "--web", "--no-zenoh",
                                 "--no-log", "--instance", str(a.instance), "--speed", a.speed,
                                 "--duration", str(a.duration),
                                 "--state-dir", str(Path(tmp) / "state")],
                                cwd=REPO, stderr=err, stdout=subprocess.DEVNULL)
        url = None
        while url is None and proc.poll() is None:
            m = re.search(r"fault console (http://\S+)", errf.read_text())
            url = m.group(1) if m else None
            time.sleep(0.01)
        c0, w0 = cpu_s(proc.pid), time.monotonic()
        page = None
        if with_tab and a.client == "browser":
            page = browser.new_page()
            page.goto(url)
        elif with_tab:   # a bare WebSocket reader in another process: no rendering
            page = subprocess.Popen([sys.executable, "-c", WS_READER, url.replace(
                "http://", "ws://").replace("/?", "/ws?")])
        last = c0
        while proc.poll() is None:
            c = cpu_s(proc.pid)
            last = c if c is not None else last
            time.sleep(0.02)
        wall = time.monotonic() - w0
        if page is not None:
            page.close() if a.client == "browser" else page.kill()
    text = errf.read_text()
    sim = float(re.search(r"([\d.]+) s sim in", text).group(1))
    m = re.search(r"fault console: (\d+) tab\(s\), (\d+) state frames, (\d+) ms CPU", text)
    ir = 0
    if a.callgrind:
        ir = int(re.search(r"^(?:summary|totals): (\d+)", (Path(tmp) / "cg.out").read_text(),
                           re.M).group(1))
    shutil.rmtree(tmp, ignore_errors=True)
    return {"tab": with_tab, "cpu": last - c0, "sim": sim, "wall": wall, "ir": ir,
            "tabs": int(m.group(1)), "frames": int(m.group(2)), "web_cpu": int(m.group(3)) / 1e3}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", default="1")
    ap.add_argument("--duration", type=float, default=20.0, help="sim seconds per run")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--instance", type=int, default=187)
    ap.add_argument("--callgrind", action="store_true",
                    help="run the emulator under callgrind and compare instruction counts")
    ap.add_argument("--client", choices=("browser", "ws"), default="browser",
                    help="what is attached: a Chromium tab, or a bare WebSocket reader")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    rows = []
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
        for k in range(2 * a.pairs):
            rows.append(one_run(b, a, with_tab=k % 2 == 1))
        b.close()
    print(f"--speed {a.speed} --duration {a.duration:g}, {a.client}: {len(rows)} runs; load "
          f"average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("tab  cpu_s   sim_s  wall_s  cpu%    cpu/sim  frames  console_cpu_s")
    for r in rows:
        print(f"{'yes' if r['tab'] else ' no'}  {r['cpu']:5.2f}  {r['sim']:6.1f}  {r['wall']:6.2f}"
              f"  {100 * r['cpu'] / r['wall']:5.1f}  {r['cpu'] / r['sim']:.4f}  {r['frames']:6d}"
              f"  {r['web_cpu']:.3f}")
    off = [r for r in rows if not r["tab"]]
    on = [r for r in rows if r["tab"]]
    pp = [100 * (y["cpu"] / y["wall"] - x["cpu"] / x["wall"]) for x, y in zip(off, on)]
    rel = [100 * ((y["cpu"] / y["sim"]) / (x["cpu"] / x["sim"]) - 1) for x, y in zip(off, on)]
    own = [100 * r["web_cpu"] / r["cpu"] for r in on]
    if a.callgrind:
        ir = [100 * (y["ir"] / x["ir"] - 1) for x, y in zip(off, on)]
        print("instructions (callgrind, whole process):", ", ".join(
            f"{x['ir']} -> {y['ir']}" for x, y in zip(off, on)),
              f"; with a tab {statistics.median(ir):+.2f} %")
    rate = [r["frames"] / r["wall"] for r in on]
    print(f"with a tab, per pair (median): CPU {statistics.median(pp):+.2f} percentage points "
          f"of a core; CPU per sim second {statistics.median(rel):+.1f} %")
    print(f"the console's own account: {statistics.median(own):.2f} % of the emulator's CPU, "
          f"{statistics.median(rate):.1f} frames per wall second")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
