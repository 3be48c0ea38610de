"""The file handling every run log shares: buffered writes, flush, idempotent close."""
from __future__ import annotations


class LogFile:
    """Base of the log writers: ``_f`` is the open file, None once closed."""

    _f = None

    def flush(self) -> None:
        if self._f is not None:
            self._f.flush()

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None
