"""The fault console in a real browser: headless Chromium (Debian's ``chromium``) driven by
Playwright against the real emulator process (`sitl run --web`), with pymavlink as the GCS
that checks what the console did. Instances 180-183.

Chromium missing is a failure, not a skip: .ci/run installs it. A screenshot of a flight
with a fault is saved in $SITL_ARTIFACTS (default: the test's temporary folder).
"""
from __future__ import annotations

import json
import os
import re
import socket
import time
from pathlib import Path

import pytest

from tests.emulator import emulator, output
from tests.rel_client import Client

pytestmark = pytest.mark.timeout(240)
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]
INST = 180
WALL_S = 60_000        # [ms] guard on any single wait in the page


def console_url(proc, wall_s: float = 30.0) -> str:
    """The URL the emulator printed (it prints its start-up lines once its ports are open)."""
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        m = re.search(r"fault console (http://\S+)", output(proc))
        if m:
            return m.group(1)
        assert proc.poll() is None, output(proc)
        time.sleep(0.05)
    raise AssertionError("no console URL printed: " + output(proc))


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: apt-get install -y chromium (.ci/run does)")
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    with emulator(INST, "--web", "--no-log", speed="4") as proc:
        url = console_url(proc)
        c = Client(INST)
        try:
            c.connect()
            c.proc, c.url = proc, url
            yield c
        finally:
            c.close()


@pytest.fixture(scope="module")
def page(browser, sim):
    pg = browser.new_page(viewport={"width": 1180, "height": 940})
    pg.errors = []
    pg.on("console", lambda m: m.type == "error" and pg.errors.append(m.text))
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    pg.goto(sim.url)
    pg.wait_for_function("() => window.sitl && sitl.state && sitl.state.t > 0", timeout=WALL_S)
    yield pg
    pg.close()


def wait_js(pg, expr: str, arg=None) -> None:
    pg.wait_for_function(expr, arg=arg, timeout=WALL_S)


def last_reply(pg) -> dict:
    return pg.evaluate("() => sitl.replies[sitl.replies.length - 1]")


def test_page_loads_without_console_errors(page, sim):
    t0 = page.evaluate("() => sitl.state.t")
    wait_js(page, "t0 => sitl.state.t > t0 + 1.0", t0)       # live: sim time moves on
    assert page.inner_text("#vehicle") == f"sysid {INST + 1}"
    assert page.inner_text("#mode") and page.inner_text("#armed") == "disarmed"
    assert page.inner_text("#speed") == "4x" and page.inner_text("#link") == "connected"
    assert page.errors == []


def test_altitude_follows_a_takeoff(page, sim):
    page.fill("#to-alt", "6")
    page.click("button[data-op=arm]")
    wait_js(page, "() => sitl.state.armed")
    page.click("button[data-op=takeoff]")
    wait_js(page, "() => parseFloat(document.getElementById('alt').textContent) > 3.0")
    assert last_reply(page) == {"ok": True, "text": "takeoff: ACCEPTED"}
    wait_js(page, "() => parseFloat(document.getElementById('alt').textContent) > 5.5"
                  " && sitl.state.mode === 'HOLD'")
    sim.wait(lambda: -sim.pos[2] > 5.5, 10.0, "MAVLink sees the climb too")
    assert page.errors == []


def test_slider_to_half_is_a_param_write_seen_over_mavlink(page, sim):
    sim.wait(lambda: sim.mode == "HOLD", 30.0, "hovering")
    page.evaluate("""() => { const s = document.getElementById('lam1');
        s.focus(); s.value = 0.5; s.dispatchEvent(new Event('input'));
        s.dispatchEvent(new Event('change')); }""")
    # the broadcast PARAM_VALUE reaches the GCS without asking, then a read confirms it
    sim.wait(lambda: sim.params.get("SIM_MOT1_LAMBDA") == 0.5, 5.0, "PARAM_VALUE broadcast")
    assert sim.get_param("SIM_MOT1_LAMBDA") == 0.5
    assert sim.get_param("SIM_MOT2_LAMBDA") == 1.0
    wait_js(page, "() => sitl.charts[0].last('lam') === 0.5")   # the strip chart plots it
    assert page.evaluate("() => sitl.charts[1].last('lam')") == 1.0
    assert last_reply(page)["text"] == "SIM_MOT1_LAMBDA = 0.5"
    wait_js(page, "() => document.getElementById('log').textContent"
                  ".includes('motor 1 effectiveness 0.50')")


def test_glitch_button_produces_the_event(page, sim):
    n_texts = len(sim.texts)
    page.fill("#gdur2", "0.4")
    page.click("#glitch2")
    wait_js(page, "() => document.getElementById('log').textContent"
                  ".includes('motor 2 effectiveness cleared')")
    log = page.inner_text("#log")
    assert log.index("motor 2 effectiveness 0.00") < log.index("motor 2 effectiveness cleared")
    assert "motor 2 glitch 0.4 s: ACCEPTED" in log
    sim.wait(lambda: any("motor 2 effectiveness cleared" in s for _, _, s in
                         sim.texts[n_texts:]), 5.0, "the GCS sees the glitch")
    assert sim.get_param("SIM_MOT2_LAMBDA") == 1.0       # restored by the vehicle
    assert page.errors == []


def test_screenshot_of_a_flight_with_a_fault(page, sim):
    """Motor 1 at 0.5 (from the slider test) and a glitch on motor 2, in flight."""
    out = Path(os.environ.get("SITL_ARTIFACTS") or sim.proc.log_tmp)
    out.mkdir(parents=True, exist_ok=True)
    sim.set_param("GF_MAX_HOR_DIST", 12.0)                  # a fence on the track
    wait_js(page, "() => sitl.geo && sitl.geo.fence_r === 12")
    wait_js(page, "() => sitl.charts[0].pts.length > 60 && sitl.state.alt > 5")
    shot = out / "console-fault.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 20_000
    print(f"console screenshot: {shot}")


@pytest.mark.parametrize("bad, why", [
    ("not json", "not a JSON request"),
    ("[1, 2]", "a JSON object"),
    ('{"op": "fly", "id": 7}', "unknown request 'fly'"),
    ('{"op": "lambda", "motor": 1, "value": 1.5}', "above the maximum 1"),
    ('{"op": "lambda", "motor": 9, "value": 0.5}', "'motor' must be 1..4"),
    ('{"op": "lambda", "motor": 1, "value": NaN}', "not a JSON request"),
    ('{"op": "arm", "sysid": 77}', "no vehicle 77"),
])
def test_bad_requests_are_refused_visibly_and_change_nothing(page, sim, bad, why):
    n = page.evaluate("() => sitl.replies.length")
    page.evaluate("m => sitl.ws.send(m)", bad)
    wait_js(page, "n => sitl.replies.length > n", n)
    r = last_reply(page)
    assert not r["ok"] and why in r["text"], r
    assert why in page.inner_text("#reply") and "refused" in page.inner_text("#reply")
    assert sim.get_param("SIM_MOT1_LAMBDA") == 0.5          # unchanged
    assert sim.armed and sim.mode == "HOLD" and -sim.pos[2] > 5.0   # still flying


def _http(url: str, path: str, token: str | None, headers: dict | None = None):
    import urllib.error
    import urllib.request
    host = url.split("/")[2]
    q = "" if token is None else f"?token={token}"
    req = urllib.request.Request(f"http://{host}{path}{q}", headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


def test_wrong_token_gets_nothing(browser, sim):
    good = sim.url.split("token=")[1]
    for token in (None, "", "x" * len(good), good[:-1]):
        for path in ("/", "/static/console.js", "/ws"):
            status, body = _http(sim.url, path, token)
            assert status == 403 and "wrong or missing token" in body, (path, token, body)
    assert _http(sim.url, "/", good, {"Host": "evil.example:80"})[0] == 421   # rebinding
    port = sim.url.split(":")[2].split("/")[0]
    for cookie in (f"sitl_console_{port}=wrong", f"sitl_console_8080={good}"):
        assert _http(sim.url, "/static/console.js", None, {"Cookie": cookie})[0] == 403
    assert _http(sim.url, "/static/console.js", None,
                 {"Cookie": f"sitl_console_{port}={good}"})[0] == 200   # the page's cookie
    pg = browser.new_page()
    try:
        resp = pg.goto(sim.url.replace(good, "not-the-token"))
        assert resp.status == 403 and "wrong or missing token" in pg.inner_text("body")
        # and a WebSocket with a wrong token is never opened: no command can be sent
        opened = pg.evaluate("""url => new Promise(done => {
            const ws = new WebSocket(url); ws.onopen = () => done(true);
            ws.onerror = () => done(false); })""",
                             sim.url.replace("http", "ws").replace("/?", "/ws?")
                             .replace(good, "not-the-token"))
        assert opened is False
    finally:
        pg.close()
    assert sim.get_param("SIM_MOT1_LAMBDA") == 0.5


def test_other_sites_pages_cannot_drive_it(sim):
    good = sim.url.split("token=")[1]
    status, body = _http(sim.url, "/ws", good, {"Origin": "http://evil.example"})
    assert status == 403 and "not accepted" in body


def _established(port: int) -> int:
    """TCP connections to 127.0.0.1:port now (from /proc/net/tcp: state 01)."""
    n = 0
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        f = line.split()
        if f[1].endswith(f":{port:04X}") and f[3] == "01":
            n += 1
    return n


def test_several_tabs_and_a_closed_tab_frees_its_connection(browser, sim, page):
    port = int(sim.url.split(":")[2].split("/")[0])
    before = _established(port)
    tabs = [browser.new_page() for _ in range(2)]
    for t in tabs:
        t.goto(sim.url)
        t.wait_for_function("() => window.sitl && sitl.state && sitl.state.t > 0", timeout=WALL_S)
    assert _established(port) >= before + 2
    t_page = page.evaluate("() => sitl.state.t")
    for t in tabs:    # every tab gets live frames
        t.wait_for_function("t0 => sitl.state.t > t0 + 0.5", arg=t_page, timeout=WALL_S)
    for t in tabs:
        t.close()
    end = time.monotonic() + 10.0
    while _established(port) > before and time.monotonic() < end:
        time.sleep(0.1)
    assert _established(port) <= before
    t0 = page.evaluate("() => sitl.state.t")
    wait_js(page, "t0 => sitl.state.t > t0 + 0.5", t0)   # the first tab is still served


def test_fleet_selector_and_signing(browser, tmp_path):
    """--count 2 with --signing-key: the console picks a vehicle; it is a local trusted
    client (its token, not the MAVLink key), so its writes apply to the vehicle picked."""
    key = tmp_path / "key.hex"
    key.write_text(bytes(range(32)).hex() + "\n")
    with emulator(182, "--web", "--no-log", "--count", "2", "--signing-key", str(key),
                  speed="4") as proc:
        url = console_url(proc)
        assert url.startswith("http://127.0.0.1:8262/?token=")
        pg = browser.new_page()
        try:
            pg.goto(url)
            pg.wait_for_function("() => window.sitl && sitl.state", timeout=WALL_S)
            assert pg.inner_text("#vehicle").split("\n") == ["sysid 183", "sysid 184"]
            pg.select_option("#vehicle", "184")
            pg.wait_for_function("() => sitl.state.sysid === 184", timeout=WALL_S)
            pg.evaluate("""() => { const s = document.getElementById('lam3');
                s.value = 0.7; s.dispatchEvent(new Event('change')); }""")
            pg.wait_for_function("() => sitl.state.lam_set[2] === 0.7", timeout=WALL_S)
            pg.select_option("#vehicle", "183")
            pg.wait_for_function("() => sitl.state.sysid === 183", timeout=WALL_S)
            assert pg.evaluate("() => sitl.state.lam_set") == [1.0, 1.0, 1.0, 1.0]
        finally:
            pg.close()


def test_web_without_aiohttp_is_one_line_and_exit_2(tmp_path):
    import subprocess
    import sys
    fake = tmp_path / "aiohttp"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('not installed (test)')\n")
    r = subprocess.run([sys.executable, "-m", "sitl", "run", "--web", "--instance", "184",
                        "--no-log", "--no-zenoh", "--state-dir", str(tmp_path / "s")],
                       cwd=Path(__file__).resolve().parent.parent, capture_output=True,
                       text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(tmp_path)})
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "pip install 'sitl[web]'" in r.stderr, r.stderr


def test_console_port_in_use_is_one_line_and_exit_1(tmp_path):
    import subprocess
    import sys
    with socket.socket() as s:
        s.bind(("127.0.0.1", 8080 + 185))
        s.listen()
        r = subprocess.run([sys.executable, "-m", "sitl", "run", "--web", "--instance", "185",
                            "--no-log", "--no-zenoh", "--state-dir", str(tmp_path / "s")],
                           cwd=Path(__file__).resolve().parent.parent, capture_output=True,
                           text=True, timeout=60)
    assert r.returncode == 1, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(lines) == 1 and "console port 127.0.0.1:8265" in lines[0], r.stderr


def test_json_frames_stay_small(page):
    frame = page.evaluate("() => JSON.stringify(sitl.state)")
    assert len(frame) < 2000, len(frame)
    assert json.loads(frame)["type"] == "state"


def test_config_key_serves_the_console_on_its_port(tmp_path):
    cfg = tmp_path / "web.yaml"
    cfg.write_text("web:\n  enabled: true\n  port: 8267\n")
    with emulator(186, "--config", str(cfg), "--no-log", speed="2") as proc:
        url = console_url(proc)
        assert url.startswith("http://127.0.0.1:8267/?token=")
        token = url.split("token=")[1]
        assert len(token) >= 40                      # 32 random bytes, URL-safe
        assert _http(url, "/", token)[0] == 200
        assert _http(url, "/", None)[0] == 403


def test_at_speed_max_frames_come_at_wall_clock_rate():
    """Sim time runs many times faster than wall time; the console's frames do not."""
    import asyncio
    import concurrent.futures

    import aiohttp

    async def read(url: str, wall_s: float):
        frames = []
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(url) as ws:
                t_end = time.monotonic() + wall_s
                while time.monotonic() < t_end:
                    msg = await ws.receive(timeout=5)
                    f = json.loads(msg.data)
                    if f["type"] == "state":
                        frames.append((time.monotonic(), f["t"], f["speed"]))
        return frames

    with emulator(188, "--web", "--no-log", speed="max") as proc:
        url = console_url(proc).replace("http://", "ws://").replace("/?", "/ws?")
        # in a thread of its own: Playwright's sync API keeps a loop running in this one
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            frames = pool.submit(asyncio.run, read(url, 3.0)).result(timeout=60)
    (w0, t0, speed), (w1, t1, _) = frames[0], frames[-1]
    assert speed is None                                   # the page shows "max"
    rate = (len(frames) - 1) / (w1 - w0)
    assert 1.0 <= rate <= 31.0, rate                        # [frames per wall second]
    assert (t1 - t0) / (w1 - w0) > 1.5, (t1 - t0, w1 - w0)  # while the sim outruns wall time
