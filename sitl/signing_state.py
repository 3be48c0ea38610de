"""The MAVLink signing state saved with the vehicle's state: our signing clock and every
signed stream's last timestamp, per instance in ``<state_dir>/instance-<N>/signing.json``
(written atomically, as the saved parameters are). Restored at start, so a signed frame
accepted before a restart (a captured "arm") is refused after it.

Saved when it changed, at most every `SAVE_PERIOD_S` of wall time (the issue asks for at
least once a minute), and at exit. After a kill -9 the stamps of the last period may be
lost: a frame accepted in the last `SAVE_PERIOD_S` before the kill could be replayed once
after it (documented in the README's threat model). The file is for one key: with another
key it is ignored. A corrupt file is set aside, as a corrupt params.json is.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable

from sitl import persist

FILE_NAME = "signing.json"
MAX_FILE_BYTES = 1 << 16   # [B] 256 streams of 4 integers fit many times
SAVE_PERIOD_S = 5.0        # [s wall] at most this long between a change and its save


class SigningStore:
    """Keeps ``policy`` (a `sitl.mavlink.signing.SigningPolicy`) saved in ``path``."""

    def __init__(self, policy: Any, path: str | Path, warn: Callable[[str], None]):
        self.policy = policy
        self.path = Path(path)
        self.warn = warn
        self._saved = (-1, -1)      # (updates, timestamp) in the file
        self._last = time.monotonic()
        self.errors = 0

    def load(self) -> bool:
        """Restore the saved state; True if it applied."""
        try:
            doc = persist.parse_json(persist.read_bounded(self.path, MAX_FILE_BYTES))
        except FileNotFoundError:
            return False
        except persist.Unreadable as e:
            persist.set_aside(self.path, str(e), self.warn, "saved signing state")
            return False
        ok = self.policy.restore(doc)
        if not ok:
            self.warn(f"sitl: saved signing state {self.path} is for another key or "
                      "malformed: not used")
        return ok

    def poll(self, now: float | None = None) -> None:
        """Save if it changed and the last save is `SAVE_PERIOD_S` old."""
        now = time.monotonic() if now is None else now
        if now - self._last >= SAVE_PERIOD_S:
            self._last = now
            self.save()

    def save(self) -> bool:
        p = self.policy
        mark = (p.updates, max(p.timestamp, p.sent_ts))
        if mark == self._saved:
            return False
        try:
            persist.atomic_write(self.path, (json.dumps({"format": 1, **p.state()})
                                             + "\n").encode())
        except OSError as e:
            if self.errors == 0:
                self.warn(f"sitl: cannot save the signing state to {self.path}: {e}")
            self.errors += 1
            return False
        self.errors = 0
        self._saved = mark
        return True

    close = save
