"""The console's web server: aiohttp on the emulator's own asyncio loop, 127.0.0.1 only.

- Access: an unguessable token (``secrets.token_urlsafe``) in the start-up URL, as Jupyter
  does. Every request, the page, its static files and the WebSocket, needs it (in the
  query, or the cookie the page sets): without it the answer is 403 and nothing is served
  or done. The Host header must name the loopback address (no DNS rebinding) and a
  WebSocket's Origin this server (no other site's page can drive it). MAVLink signing does
  not apply: the console is a local trusted client of the process, like its config file.
- Live data: one WebSocket per browser tab. The tab gets a ``state`` frame of its selected
  vehicle at a wall-clock rate (<= 30 Hz, whatever --speed; at --speed max also within
  1 % of the process's CPU, so the simulation is never slowed more), ``events`` as they
  happen, ``geo`` when the mission or fence changes. Frames are sampled between physics chunks, so
  the console costs the simulation only the sampling itself; with no tab open it costs
  nothing (no task runs). A closed tab ends its task.
- Requests (JSON ``{"op": ..., "id": ...}``) go to `VehicleConsole.request`; each gets one
  ``reply`` (``ok``, ``text``); malformed ones are refused with the reason and do nothing.
"""
from __future__ import annotations

import asyncio
import hmac
import json
import os
import secrets
import time
from pathlib import Path

from aiohttp import WSMsgType, web

from sitl.web.console import BadRequest, VehicleConsole

STATIC = Path(__file__).resolve().parent / "static"
PORT_BASE = 8080          # the console of instance i listens on 8080 + i
MAX_RATE_HZ = 30.0        # [Hz wall] state frames per tab at most
MAX_MSG_BYTES = 4096      # a request is small; more is refused by aiohttp
MAX_SHARE = 0.01          # at --speed max the tabs take at most this share of the CPU
GEO_EVERY_S = 1.0         # [s wall] how often the mission / fence is compared
COOKIE = "sitl_console_{}"   # per port: cookies are per host, and consoles differ by port
CONTENT_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css",
                 ".png": "image/png", ".svg": "image/svg+xml"}


def _refuse(text: str, status: int = 403) -> web.Response:
    return web.Response(status=status, text=f"sitl console: {text}\n",
                        headers={"Cache-Control": "no-store"})


class ConsoleServer:
    """``slots``: (VehicleView, MavlinkNode) per vehicle; ``speed``: the clock's factor
    (None = max); ``port``: TCP port on 127.0.0.1; ``rate_hz``: state frames per tab."""

    def __init__(self, slots, speed: float | None, port: int, rate_hz: float = MAX_RATE_HZ,
                 token: str | None = None):
        self.vehicles = {v.sysid: VehicleConsole(v, node, speed) for v, node in slots}
        self.speed = speed
        self._cpu_mark = (time.monotonic(), time.process_time(), 1.0)  # wall, cpu, cpu/wall
        self._cost = 0.0          # [s] CPU of one frame, smoothed
        self.port = port
        self.period_s = 1.0 / min(MAX_RATE_HZ, rate_hz)
        self.token = token or secrets.token_urlsafe(32)
        self.cookie = COOKIE.format(port)
        self.hosts = {f"127.0.0.1:{port}", f"localhost:{port}"}
        self.origins = {f"http://{h}" for h in self.hosts}
        self.files = {p.name: p for p in STATIC.iterdir() if p.suffix in CONTENT_TYPES}
        self.tabs: set = set()
        self.frames_sent = 0
        self.refused = 0
        self.tabs_served = 0
        self.cpu_s = 0.0          # [s] CPU time of this thread spent sampling and sending
        self._runner: web.AppRunner | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/?token={self.token}"

    # --- lifecycle ----------------------------------------------------------------------
    async def start(self) -> None:
        app = web.Application(middlewares=[self._guard], client_max_size=MAX_MSG_BYTES)
        app.router.add_get("/", self._index)
        app.router.add_get("/ws", self._ws)
        app.router.add_get("/static/{name}", self._static)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        # SO_REUSEADDR: a restart may bind while the last run's connections are in
        # TIME_WAIT (on Linux it never lets two servers listen on one port)
        site = web.TCPSite(self._runner, "127.0.0.1", self.port, reuse_address=True)
        try:
            await site.start()
        except OSError as e:
            await self._runner.cleanup()
            self._runner = None
            raise OSError(e.errno, os.strerror(e.errno) if e.errno else str(e)) from None

    async def close(self) -> None:
        for ws in list(self.tabs):
            await ws.close()
        if self._runner is not None:
            await self._runner.cleanup()
            self._runner = None

    def summary(self) -> str:
        return (f"fault console: {self.tabs_served} tab(s), {self.frames_sent} state frames, "
                f"{self.cpu_s * 1e3:.0f} ms CPU sampling and sending, {self.refused} refused")

    # --- access -------------------------------------------------------------------------
    def _authorised(self, request: web.Request) -> bool:
        given = request.query.get("token") or request.cookies.get(self.cookie) or ""
        return hmac.compare_digest(given.encode(), self.token.encode())

    @web.middleware
    async def _guard(self, request: web.Request, handler):
        if request.host not in self.hosts:
            self.refused += 1
            return _refuse("wrong Host: open the console as http://127.0.0.1:<port>/", 421)
        if not self._authorised(request):
            self.refused += 1
            return _refuse("wrong or missing token: open the URL 'sitl run --web' printed")
        origin = request.headers.get("Origin")
        if origin is not None and origin not in self.origins:
            self.refused += 1
            return _refuse(f"requests from {origin[:60]} are not accepted")
        resp = await handler(request)
        if not resp.prepared:   # a WebSocket is already prepared (101): headers sent
            resp.headers["Cache-Control"] = "no-store"
            resp.headers["X-Frame-Options"] = "DENY"
            resp.headers["Referrer-Policy"] = "no-referrer"
            resp.headers["Content-Security-Policy"] = (
                "default-src 'self'; connect-src 'self' ws://127.0.0.1:{0} ws://localhost:{0};"
                " img-src 'self' data:; frame-ancestors 'none'".format(self.port))
        return resp

    async def _index(self, request: web.Request) -> web.Response:
        resp = web.FileResponse(STATIC / "index.html",
                                headers={"Content-Type": "text/html; charset=utf-8"})
        if request.query.get("token"):
            resp.set_cookie(self.cookie, self.token, httponly=True, samesite="Strict", path="/")
        return resp

    async def _static(self, request: web.Request) -> web.StreamResponse:
        path = self.files.get(request.match_info["name"])
        if path is None:
            return _refuse("no such file", 404)
        return web.FileResponse(path, headers={
            "Content-Type": CONTENT_TYPES[path.suffix] + "; charset=utf-8"})

    # --- one tab ------------------------------------------------------------------------
    async def _ws(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(max_msg_size=MAX_MSG_BYTES, heartbeat=10.0)
        await ws.prepare(request)
        self.tabs.add(ws)
        self.tabs_served += 1
        tab = {"sysid": min(self.vehicles), "seq": 0, "geo": None}
        sender = asyncio.ensure_future(self._send_loop(ws, tab))
        try:
            await ws.send_str(json.dumps({"type": "hello", "vehicles": sorted(self.vehicles),
                                          "rate_hz": 1.0 / self.period_s}))
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    await self._on_request(ws, tab, msg.data)
                elif msg.type == WSMsgType.BINARY:
                    await self._reply(ws, None, False, "refused: binary frames are not requests")
        finally:
            sender.cancel()
            self.tabs.discard(ws)
        return ws

    async def _reply(self, ws, rid, ok: bool, text: str) -> None:
        if not ok:
            self.refused += 1
        await ws.send_str(json.dumps({"type": "reply", "id": rid, "ok": ok, "text": text}))

    async def _on_request(self, ws, tab: dict, data: str) -> None:
        try:
            req = json.loads(data, parse_constant=_no_constant)
        except ValueError:
            await self._reply(ws, None, False, "refused: not a JSON request")
            return
        if not isinstance(req, dict):
            await self._reply(ws, None, False, "refused: a request is a JSON object")
            return
        rid = req.get("id") if isinstance(req.get("id"), (int, str)) else None
        sysid = req.get("sysid", tab["sysid"])
        vc = self.vehicles.get(sysid) if isinstance(sysid, int) else None
        if vc is None:
            have = ", ".join(map(str, sorted(self.vehicles)))
            await self._reply(ws, rid, False,
                              f"refused: no vehicle {str(sysid)[:20]} (sysid {have})")
            return
        if req.get("op") == "select":
            tab.update(sysid=sysid, seq=0, geo=None)
            await self._reply(ws, rid, True, f"vehicle {sysid}")
            return
        try:
            ok, text = vc.request(req)
        except BadRequest as e:
            ok, text = False, f"refused: {e}"
        await self._reply(ws, rid, ok, text)

    def _period(self, cost_s: float) -> float:
        """[s wall] until a tab's next frame. In real time the sim sleeps between chunks and
        the console samples in that idle time: the configured rate. At --speed max every
        microsecond is taken from the sim: the tabs together keep within MAX_SHARE of the
        process's CPU (measured over the last second), which on a busy machine (the
        emulator getting a fraction of a core) means fewer frames, never a slower sim."""
        if self.speed is not None:
            return self.period_s
        now, cpu = time.monotonic(), time.process_time()
        w0, c0, rate = self._cpu_mark
        if now - w0 >= 1.0:
            rate = (cpu - c0) / (now - w0)
            self._cpu_mark = (now, cpu, rate)
        self._cost = 0.9 * self._cost + 0.1 * cost_s if self._cost else cost_s
        return max(self.period_s, len(self.tabs) * self._cost / (MAX_SHARE * max(rate, 1e-3)))

    async def _send_loop(self, ws, tab: dict) -> None:
        """State at the wall-clock rate; events and geometry when there are new ones."""
        next_geo = 0.0
        due = time.monotonic()
        try:
            while not ws.closed:
                c0 = time.thread_time()
                vc = self.vehicles[tab["sysid"]]
                now = time.monotonic()
                if now >= next_geo:
                    next_geo = now + GEO_EVERY_S
                    g = json.dumps(vc.geo())
                    if g != tab["geo"]:
                        tab["geo"] = g
                        await ws.send_str(g)
                new = vc.events_after(tab["seq"])
                if new:
                    tab["seq"] = new[-1]["seq"]
                    await ws.send_str(json.dumps({"type": "events", "sysid": vc.sysid,
                                                  "events": new}))
                await ws.send_str(vc.state_json())
                self.frames_sent += 1
                cost = time.thread_time() - c0
                self.cpu_s += cost
                # on a wall-clock grid (a late frame does not delay the next ones)
                due = max(due + self._period(cost), time.monotonic() - self.period_s)
                await asyncio.sleep(max(0.0, due - time.monotonic()))
        except (ConnectionError, RuntimeError, asyncio.CancelledError):
            pass   # the tab went away: its task ends here


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number here")
