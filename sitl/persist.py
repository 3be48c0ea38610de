"""Parameters a user changed, saved per instance and loaded at the next start.

File: ``<state_dir>/instance-<N>/params.json`` with ``{"format": 1, "params": {NAME: value}}``
(state_dir: ``--state-dir``, else ``$SITL_STATE_DIR``, else ``$XDG_STATE_HOME/sitl``, else
``~/.local/state/sitl``).

Crash safety: every save writes a temporary file in the same directory, fsyncs it, renames
it over the old file (atomic on POSIX) and fsyncs the directory. A SIGKILL at any moment
leaves either the old or the new file, never a mix; leftover temporary files are removed at
the next load. A file that cannot be read or parsed is renamed aside to
``params.json.corrupt-<UTC time>`` (kept for inspection), reported in one line, and the
vehicle starts on its defaults.

Only parameters declared with ``persist=True`` are saved (fault parameters such as
SIM_MOTn_LAMBDA start at their config value on every launch). Saving is cheap to request
(`ParamPersist.mark`): the app calls `flush` after each loop iteration, so a burst of
PARAM_SETs costs one write.
"""
from __future__ import annotations

import json
import os
import stat
import sys
import time
from pathlib import Path
from typing import Any, Callable

FORMAT = 1
FILE_NAME = "params.json"
MAX_FILE_BYTES = 1 << 20  # [B] a params file larger than this is treated as corrupt
FLUSH_PERIOD = 0.1        # [s wall] at most one write per period while params keep changing


def default_state_dir() -> Path:
    """``$SITL_STATE_DIR``, else ``$XDG_STATE_HOME/sitl``, else ``~/.local/state/sitl``."""
    if os.environ.get("SITL_STATE_DIR"):
        return Path(os.environ["SITL_STATE_DIR"])
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "sitl"


def params_path(instance: int, state_dir: str | Path | None = None) -> Path:
    root = Path(state_dir) if state_dir is not None else default_state_dir()
    return root / f"instance-{int(instance)}" / FILE_NAME


LOCK_NAME = "lock"


class StateLocked(RuntimeError):
    """Another process runs on this instance's state directory; ``str(e)`` is one line."""


def lock_instance(instance: int, state_dir: str | Path | None = None) -> int:
    """Hold ``<state_dir>/instance-<N>/lock`` (flock, released when the process ends, even
    by kill -9) and return its fd; `StateLocked` at once if another process holds it."""
    import fcntl

    d = params_path(instance, state_dir).parent
    d.mkdir(parents=True, exist_ok=True)
    path = d / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
                 | getattr(os, "O_NOFOLLOW", 0), 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        try:
            pid = os.read(fd, 32).decode("ascii", "replace").strip() or "?"
        except OSError:
            pid = "?"
        os.close(fd)
        raise StateLocked(f"instance {instance}: its saved state {d} is in use by another "
                          f"sitl run (pid {pid}): stop that one, or use another --instance "
                          "or --state-dir") from None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return fd


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a crash leaves the old or the new content."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            view = view[n:]
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    dfd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dfd)  # make the rename itself durable
    finally:
        os.close(dfd)


def _remove_stale_tmp(path: Path) -> None:
    try:
        for p in path.parent.glob(f".{path.name}.tmp-*"):
            try:
                p.unlink()
            except OSError:
                pass
    except OSError:
        pass


def set_aside(path: Path, reason: str, warn: Callable[[str], None],
              what: str = "saved parameters") -> None:
    """Rename an unreadable state file to ``<name>.corrupt-<UTC time>``, in one line."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    aside = path.with_name(f"{path.name}.corrupt-{stamp}")
    n = 1
    while aside.exists():
        aside = path.with_name(f"{path.name}.corrupt-{stamp}-{n}")
        n += 1
    try:
        os.replace(path, aside)
        warn(f"sitl: {what} {path} unreadable ({reason}); kept as {aside.name}, "
             f"starting on defaults")
    except OSError as e:
        warn(f"sitl: {what} {path} unreadable ({reason}) and could not be moved "
             f"aside ({e.strerror}); starting on defaults")


class Unreadable(Exception):
    """A state file that must not be read (or could not be): ``str(e)`` is the reason."""


def read_bounded(path: Path, max_bytes: int) -> bytes:
    """The content of the *regular* file ``path``, at most ``max_bytes``: opened without
    blocking (a FIFO or a device in its place cannot hang the start), checked with fstat
    before reading. FileNotFoundError if absent; `Unreadable` with the reason otherwise."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) \
        | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise
    except OSError as e:
        raise Unreadable(e.strerror or str(e)) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise Unreadable("not a regular file")
        if st.st_size > max_bytes:
            raise Unreadable(f"larger than {max_bytes} bytes")
        chunks, n = [], 0
        while n <= max_bytes:
            b = os.read(fd, max_bytes + 1 - n)
            if not b:
                break
            chunks.append(b)
            n += len(b)
        if n > max_bytes:
            raise Unreadable(f"larger than {max_bytes} bytes")
        return b"".join(chunks)
    except OSError as e:
        raise Unreadable(e.strerror or str(e)) from None
    finally:
        os.close(fd)


def parse_json(raw: bytes) -> Any:
    """JSON from a state file; `Unreadable` for invalid text, invalid JSON, or nesting too
    deep to parse (json raises RecursionError there, which must not end the start)."""
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        raise Unreadable(f"invalid JSON: {e}") from None
    except RecursionError:
        raise Unreadable("invalid JSON: nested too deeply") from None


def read_saved(path: Path, warn: Callable[[str], None]) -> dict[str, Any]:
    """The saved ``{name: value}`` mapping, or {} (no file, or corrupt: set aside)."""
    _remove_stale_tmp(path)
    try:
        doc = parse_json(read_bounded(path, MAX_FILE_BYTES))
    except FileNotFoundError:
        return {}
    except Unreadable as e:
        set_aside(path, str(e), warn)
        return {}
    if (not isinstance(doc, dict) or doc.get("format") != FORMAT
            or not isinstance(doc.get("params"), dict)):
        set_aside(path, "not a sitl params file", warn)
        return {}
    return doc["params"]


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def load_valid(path: Path, decl: Callable[[str], Any],
               warn: Callable[[str], None] = _stderr) -> dict[str, Any]:
    """The saved values that may be applied: declared, ``persist=True`` and valid for the
    declaration (``decl(name)`` -> Param or None). Skipped entries are named in one line."""
    applied: dict[str, Any] = {}
    skipped: list[str] = []
    for name, value in read_saved(path, warn).items():
        p = decl(name) if isinstance(name, str) else None
        if p is None or not p.persist or p.section is not None:
            skipped.append(str(name))
            continue
        try:
            applied[name] = p.coerce(value)
        except ValueError as e:
            skipped.append(f"{name} ({e})")
    if skipped:
        warn(f"sitl: ignored saved parameters in {path}: {', '.join(skipped[:10])}"
             + (" ..." if len(skipped) > 10 else ""))
    return applied


def prepare(cfg: Any, instance: int, state_dir: str | Path | None = None, wipe_params: bool = False,
            warn: Callable[[str], None] = _stderr) -> tuple[Any, dict[str, Any], Path]:
    """For the app, before building the vehicle of ``instance``: (a copy of ``cfg`` whose
    ``params`` include the saved values, the saved values, the file path). With
    ``wipe_params`` the file is deleted first (one line says so). Attach afterwards with
    ``ParamPersist(vehicle.params, path).attach(saved)``."""
    import dataclasses

    from sitl import paramdefs

    path = params_path(instance, state_dir)
    if wipe_params:
        if wipe(instance, state_dir):
            warn(f"sitl: saved parameters of instance {instance} wiped ({path}); "
                 f"starting on defaults")
        saved: dict[str, Any] = {}
    else:
        by_name = {p.name: p for p in paramdefs.MAVLINK}
        saved = load_valid(path, by_name.get, warn)
    if saved:
        cfg = dataclasses.replace(cfg, params={**cfg.params, **saved})
    return cfg, saved, path


def prepare_fleet(cfg: Any, first: int, count: int, state_dir: str | Path | None,
                  wipe_params: bool, warn: Callable[[str], None] = _stderr) -> list[tuple]:
    """`prepare` for instances ``first .. first + count - 1``; ``(cfg, {}, None)`` each
    without a state dir. Says which saved values were loaded: state is per user, not per
    clone, so a user must see what came from it."""
    out = []
    for i in range(first, first + count):
        if state_dir is None:
            out.append((cfg, {}, None))
            continue
        vcfg, saved, path = prepare(cfg, i, state_dir, wipe_params, warn)
        if saved:
            warn(loaded_line(i, path, saved, cfg))
        out.append((vcfg, saved, path))
    return out


#: How many differing saved values the start-up line names before "and N more".
SHOWN = 4


def _fmt(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def loaded_line(instance: int, path: Path, saved: dict[str, Any], cfg: Any) -> str:
    """The start-up line for saved values applied to ``instance`` (from `prepare`): how many,
    from where, the ones that differ from the config's values (``cfg.params``: its file or
    the declared defaults), and the way back to the config."""
    differ = [f"{k}={_fmt(v)}" for k, v in sorted(saved.items()) if cfg.params.get(k) != v]
    if not differ:
        which = "all equal to the config's values"
    else:
        more = len(differ) - SHOWN
        which = ("not the config's: " + ", ".join(differ[:SHOWN])
                 + (f" and {more} more" if more > 0 else ""))
    n = len(saved)
    return (f"sitl: instance {instance}: loaded {n} saved parameter{'s' if n != 1 else ''} "
            f"from {path} ({which}); --wipe-params starts on the config's values")


class ParamPersist:
    """Keeps the saved file of one instance in step with a `sitl.params.ParamStore`.

    Usage: ``pp = ParamPersist(store, path); pp.load(); ...; pp.flush()`` (after each loop
    iteration and at exit). `load` applies the saved values and subscribes to later changes;
    a change made afterwards (by a user over MAVLink) marks the file dirty.
    """

    def __init__(self, store: Any, path: str | Path, warn: Callable[[str], None] = _stderr):
        self.store = store
        self.path = Path(path)
        self.warn = warn
        self.saved: dict[str, Any] = {}  # what the file holds (or will, after flush)
        self.dirty = False
        self.writes = 0
        self.errors = 0
        self.min_interval_s = FLUSH_PERIOD  # a restore of hundreds of params: few fsyncs
        self._last_write = -1e9

    def load(self) -> dict[str, Any]:
        """Apply saved values to the store (see `load_valid`), then follow the store's
        changes. Returns what was applied."""
        applied = load_valid(self.path, self.store.decl, self.warn)
        self.store.update(applied.items())
        self.attach(applied)
        return applied

    def attach(self, applied: dict[str, Any]) -> None:
        """Follow the store's changes from now on; ``applied``: what the store already holds
        from the file (e.g. put into the config before the vehicle was built)."""
        self.saved = dict(applied)
        self.store.subscribe(self._on_change)

    def _on_change(self, name: str, value: Any) -> None:
        decl = self.store.decl(name)
        if decl is None or not decl.persist:
            return
        if self.saved.get(name, _MISSING) == value:
            return
        self.saved[name] = value
        self.dirty = True

    def mark(self, name: str, value: Any) -> None:
        """Record a user change explicitly (same as the store listener)."""
        self._on_change(name, value)

    def close(self) -> bool:
        """Write what is pending now (at exit)."""
        return self.flush(force=True)

    def save_now(self) -> bool:
        """Write what is pending now (before PARAM_SET echoes go out)."""
        return self.flush(force=True)

    def flush(self, force: bool = False) -> bool:
        """Write the file if anything changed since the last write and the last write is
        ``min_interval_s`` old (or ``force``). Returns True if it wrote. A failing write is
        reported (once per failure streak) and retried later; the vehicle is never
        affected."""
        if not self.dirty:
            return False
        now = time.monotonic()
        if not force and now - self._last_write < self.min_interval_s:
            return False
        self._last_write = now
        doc = {"format": FORMAT, "params": {k: self.saved[k] for k in sorted(self.saved)}}
        data = (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode()
        try:
            atomic_write(self.path, data)
        except (OSError, ValueError) as e:
            if self.errors == 0:
                self.warn(f"sitl: cannot save parameters to {self.path}: {e}")
            self.errors += 1
            return False
        self.errors = 0
        self.dirty = False
        self.writes += 1
        return True


def wipe(instance: int, state_dir: str | Path | None = None) -> bool:
    """``sitl run --wipe-params``: delete the saved file of ``instance``. True if one existed."""
    path = params_path(instance, state_dir)
    _remove_stale_tmp(path)
    try:
        path.unlink()
        return True
    except FileNotFoundError:
        return False


class _Missing:
    def __eq__(self, other: object) -> bool:  # never equal to a value
        return False

    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()
