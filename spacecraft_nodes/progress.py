"""The one progress bar of every ``spacecraft sweep``: a tqdm bar on stderr.

A sweep's core function takes a plain callback ``progress(done, total, what)`` (no terminal code
in the core); the command wraps it in :class:`SweepProgress`, which draws one bar per sweep.
Sweeps that run the node graph pass ``log_path``: while the bar is open, everything else written
to the process's stderr (the nodes' ``[INFO]``/``[WARN]`` console lines, warnings) goes to that
file instead, so the bar stays readable and no log line is lost.
"""
from __future__ import annotations

import os
import sys
import threading
from pathlib import Path
from typing import IO

from tqdm import tqdm

__all__ = ['SweepProgress']


class SweepProgress:
    """A tqdm bar labelled ``[label]``, callable as ``progress(done, total, what)``.

    Parameters
    ----------
    label : str
        The sweep's name (``sse-bias``, ``inertia``, ...).
    total : int, optional
        Number of units; a callback call may change it.
    unit : str
        What one unit is (``run``, ``delta``, ``value``).
    log_path : path, optional
        Redirect the process's stderr (file descriptor 2) to this file while the bar is open.
    heartbeat_s : float, optional
        Redraw the bar (its elapsed time) every so many seconds, for one long unit of work.
    stream : file, optional
        Where the bar is drawn (default: stderr as it was when the bar opened).

    Example
    -------
    >>> with SweepProgress('demo', total=2, stream=open(os.devnull, 'w')) as progress:
    ...     progress(1, 2, 'first')
    ...     progress(2, 2, 'second')
    """

    def __init__(self, label: str, total: int | None = None, unit: str = 'run', *,
                 log_path: str | Path | None = None, heartbeat_s: float | None = None,
                 stream: IO[str] | None = None):
        self.label, self.total, self.unit = label, total, unit
        self.log_path = None if log_path is None else Path(log_path)
        self.heartbeat_s = heartbeat_s
        self._stream = stream
        self._saved_fd: int | None = None
        self._log = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.bar: tqdm | None = None

    def __enter__(self) -> 'SweepProgress':
        stream = self._stream
        if self.log_path is not None and stream is None:
            stream = self._redirect_stderr()
        self.bar = tqdm(total=self.total, desc=f'[{self.label}]', unit=self.unit,
                        file=stream if stream is not None else sys.stderr, leave=True,
                        dynamic_ncols=True)
        if self.heartbeat_s:
            self._thread = threading.Thread(target=self._beat, daemon=True)
            self._thread.start()
        return self

    def __call__(self, done: int, total: int | None = None, what: object = '') -> None:
        """Record that ``done`` of ``total`` units are finished, the last being ``what``."""
        if total is not None and total != self.bar.total:
            self.bar.total = total
        if what != '':
            self.bar.set_postfix_str(str(what), refresh=False)
        self.bar.n = done
        self.bar.refresh()

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.bar.close()
        self._restore_stderr()

    def _beat(self) -> None:
        while not self._stop.wait(self.heartbeat_s):
            self.bar.refresh()

    def _redirect_stderr(self) -> IO[str] | None:
        try:
            fd = sys.__stderr__.fileno()
        except (AttributeError, OSError, ValueError):
            return None                       # no real stderr (embedded): leave it alone
        sys.__stderr__.flush()
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, 'a', encoding='utf-8')
        self._saved_fd = os.dup(fd)
        os.dup2(self._log.fileno(), fd)
        return os.fdopen(os.dup(self._saved_fd), 'w', buffering=1, encoding='utf-8')

    def _restore_stderr(self) -> None:
        if self._saved_fd is None:
            return
        if self.bar is not None and self.bar.fp not in (sys.stderr, sys.__stderr__):
            self.bar.fp.close()
        sys.__stderr__.flush()
        os.dup2(self._saved_fd, sys.__stderr__.fileno())
        os.close(self._saved_fd)
        self._saved_fd = None
        self._log.close()
