"""The MAVLink shell: SERIAL_CONTROL on PX4's shell device (SERIAL_CONTROL_DEV_SHELL), as
PX4's NuttShell answers QGroundControl's MAVLink Console and MAVSDK's Shell plugin.

Input bytes (any number of SERIAL_CONTROL messages, flag REPLY clear) are echoed as NSH
echoes typed characters and collected per peer until a newline; the line runs and its
output, then the ``nsh> `` prompt, go back as SERIAL_CONTROL replies (flags REPLY,
device SHELL, up to 70 bytes each) to that peer. Ctrl-C stops a running ``listener -n``.

The commands (`sitl.mavlink.shell_cmds`) act through the same calls as their MAVLink
counterparts: ``param set`` through the PARAM_SET path, ``failure`` through the
INJECT_FAILURE command handler, ``commander`` through the `VehicleView` commands. A bug
in a command prints an error line; it never reaches the vehicle. With signing on,
SERIAL_CONTROL must be signed to be acted on (`signing.PROTECTED`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mav


DEV_SHELL = mav.SERIAL_CONTROL_DEV_SHELL          # 10
FLAG_REPLY = mav.SERIAL_CONTROL_FLAG_REPLY        # 1
DATA_LEN = 70                                     # [B] SERIAL_CONTROL.data
PROMPT = "nsh> "
MAX_LINE = 512                                    # [chars] longer input is refused
MAX_SESSIONS = 16


@dataclass
class Session:
    """One peer's shell: its input line and where its output goes."""

    ctx: object
    line: str = ""
    jobs: list = field(default_factory=list)      # running `listener -n` jobs


class Shell:
    """The shell of one node (`sitl.mavlink.node.MavlinkNode`). ``clock_describe``: the
    app sets it to a function naming the speed factor (`sitl` and `top` print it)."""

    def __init__(self, node):
        self.node = node
        self.sessions: dict[tuple, Session] = {}
        self.clock_describe = None
        self.wall0 = time.monotonic()
        self.cpu0 = time.process_time()
        self.sim0 = node.vehicle.t_us

    # --- SERIAL_CONTROL in ---------------------------------------------------------------
    def handle(self, node, msg, ctx) -> None:
        if msg.device != DEV_SHELL or msg.flags & FLAG_REPLY:
            return
        ts = getattr(msg, "target_system", 0)
        if ts not in (0, node.sysid):
            return
        key = (ctx.link.name, ctx.addr)
        s = self.sessions.get(key)
        if s is None:
            if len(self.sessions) >= MAX_SESSIONS:
                self.sessions.pop(next(iter(self.sessions)))
            s = self.sessions[key] = Session(ctx)
        s.ctx = ctx
        n = max(0, min(int(msg.count), DATA_LEN))
        text = bytes(msg.data[:n]).decode("utf-8", errors="replace")
        out = []
        for ch in text:
            if ch in "\r\n":
                line, s.line = s.line, ""
                res = self.run(s, line)
                out.append("\n" + res + ("" if s.jobs else PROMPT))   # listener -n: later
            elif ch == "\x03":                       # Ctrl-C
                s.jobs.clear()
                s.line = ""
                out.append("^C\n" + PROMPT)
            elif ch in "\x08\x7f":
                if s.line:
                    s.line = s.line[:-1]
                    out.append("\x08 \x08")
            elif ch.isprintable() or ch == "\t":
                if len(s.line) < MAX_LINE:
                    s.line += ch
                    out.append(ch)
        if out:
            self.write(s, "".join(out))

    def run(self, s: Session, line: str) -> str:
        """Output of one command line (ends with a newline, or is empty)."""
        words = line.split()
        if not words:
            return ""
        from sitl.mavlink import shell_cmds  # on first use: `sitl run` starts without it
        fn = shell_cmds.COMMANDS.get(words[0])
        if fn is None:
            return f"nsh: {words[0]}: command not found\n"
        try:
            out = fn(self, s, words[1:])
        except Exception as e:  # a bug in a command: say so, keep the vehicle flying
            self.node.log_error(f"shell {words[0]}", e)
            out = f"ERROR [{words[0]}] internal error: {type(e).__name__}"
        return out if not out or out.endswith("\n") else out + "\n"

    # --- SERIAL_CONTROL out --------------------------------------------------------------
    def write(self, s: Session, text: str) -> None:
        raw = text.encode("utf-8", errors="replace")
        ctx = s.ctx
        for i in range(0, len(raw), DATA_LEN):
            chunk = raw[i:i + DATA_LEN]
            self.node.reply(ctx, mav.MAVLink_serial_control_message(
                DEV_SHELL, FLAG_REPLY, 0, 0, len(chunk), list(chunk.ljust(DATA_LEN, b"\0"))))

    def poll(self) -> None:
        """Running `listener -n N` jobs print their next sample when due (sim time)."""
        try:
            self._poll()
        except Exception as e:  # a bug in a listener: it stops, the node goes on
            self.node.log_error("shell listener", e)
            for s in self.sessions.values():
                s.jobs.clear()

    def _poll(self) -> None:
        t = self.node.vehicle.t_us
        for s in self.sessions.values():
            if not s.jobs:
                continue
            out = []
            for job in list(s.jobs):
                if t >= job.next_us:
                    out.append(job.step(self, t))
                    if job.left <= 0:
                        s.jobs.remove(job)
                        if not s.jobs:
                            out.append(PROMPT)
            if out:
                self.write(s, "".join(out))
