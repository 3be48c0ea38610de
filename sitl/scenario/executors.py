"""Where campaign runs execute. One interface, two engines:

- `LocalExecutor`: a process pool on this machine (default; N workers = cores).
- `DaskExecutor`: an existing Dask distributed cluster, given its scheduler address
  (``tcp://host:port``). Optional extra ``pip install sitl[campaign]``; every worker
  host needs the sitl package (the run function starts ``python -m sitl run`` there).

Dask rather than Ray: it is pure Python wheels (a few MB, no native raylet or object store
to start), a LocalCluster comes up in a second or two inside a test, its scheduler address
is a plain tcp:// URL, and plain futures + as_completed are all a campaign needs.

`imap_unordered(fn, items)` yields ``(item, result)`` as runs finish; ``fn`` must be a
picklable top-level function. `cancel()` drops what has not started (Ctrl-C).
"""
from __future__ import annotations

import os
import signal
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Callable, Iterable, Iterator


STOP_EVENT = None  # set in each pool worker: the parent asks running runs to stop


def set_pdeathsig(sig: int = signal.SIGTERM) -> None:
    """Linux: get ``sig`` when the parent process dies (so nothing outlives a killed
    campaign). Best effort elsewhere."""
    try:
        import ctypes
        ctypes.CDLL(None).prctl(1, int(sig))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def stop_requested() -> bool:
    return STOP_EVENT is not None and STOP_EVENT.is_set()


def _worker_init(stop_event) -> None:
    """Ctrl-C is the parent's to handle (a pool worker dying of KeyboardInterrupt hangs
    the pool): the parent sets ``stop_event`` and the running runs end at their next wait,
    stopping their emulators on the way out."""
    global STOP_EVENT
    STOP_EVENT = stop_event
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    set_pdeathsig()


class LocalExecutor:
    def __init__(self, jobs: int | None = None):
        self.jobs = max(1, jobs or os.cpu_count() or 1)
        import multiprocessing as mp
        # fork: workers start in milliseconds and inherit the imported modules.
        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
        self._stop = ctx.Event()
        self._pool = ProcessPoolExecutor(self.jobs, mp_context=ctx, initializer=_worker_init,
                                         initargs=(self._stop,))
        self._pending: dict = {}

    def imap_unordered(self, fn: Callable, items: Iterable) -> Iterator[tuple[Any, Any]]:
        items = iter(items)
        # Keep only a few runs queued beyond the workers, so Ctrl-C leaves little to cancel.
        for it in items:
            self._pending[self._pool.submit(fn, it)] = it
            if len(self._pending) >= 2 * self.jobs:
                break
        while self._pending:
            done, _ = wait(self._pending, return_when=FIRST_COMPLETED)
            for fut in done:
                it = self._pending.pop(fut)
                nxt = next(items, None)
                if nxt is not None:
                    self._pending[self._pool.submit(fn, nxt)] = nxt
                yield it, fut.result()

    def cancel(self) -> None:
        """Drop queued runs and make the running ones stop at their next wait."""
        self._stop.set()
        for fut in self._pending:
            fut.cancel()
        self._pending.clear()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def describe(self) -> str:
        return f"local processes x{self.jobs}"


class DaskExecutor:
    def __init__(self, address: str, jobs: int | None = None):
        try:
            from distributed import Client
        except ImportError as e:
            raise SystemExit("the Dask executor needs the optional extra: "
                             "pip install 'sitl[campaign]' (dask[distributed])") from e
        self.client = Client(address, timeout=30)
        self.jobs = jobs
        self._futures: dict = {}

    def imap_unordered(self, fn: Callable, items: Iterable) -> Iterator[tuple[Any, Any]]:
        from distributed import as_completed
        futs = []
        for it in items:
            # pure=False: identical inputs are still separate runs; retries=0: a failed run
            # reports itself as a row, it does not raise.
            f = self.client.submit(fn, it, pure=False)
            self._futures[f] = it
            futs.append(f)
        for f in as_completed(futs):
            it = self._futures.pop(f)
            yield it, f.result()

    def cancel(self) -> None:
        if self._futures:
            self.client.cancel(list(self._futures))
        self._futures.clear()

    def close(self) -> None:
        self.client.close()

    def describe(self) -> str:
        n = len(self.client.scheduler_info().get("workers", {}))
        return f"dask cluster {self.client.scheduler.address} ({n} workers)"


def make_executor(cluster: str | None, jobs: int | None):
    return DaskExecutor(cluster, jobs) if cluster else LocalExecutor(jobs)
