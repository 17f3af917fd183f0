"""``spacecraft ...`` in a subprocess for tests that drive a live graph, ended whatever happens.

A test that starts a graph running "until stopped" (``duration_s=100000``) and then fails an
assertion must not leave that graph running: it would talk on the domain for the rest of the
session.  Every :class:`GraphProcess` is registered, and ``tests/conftest.py`` ends the ones a test
started when that test ends (those a module-scoped fixture started, when the module ends): Ctrl-C
first, so the bag closes, then SIGKILL — the node processes follow their orchestrator
(``PR_SET_PDEATHSIG``).
"""
from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time

CLI = [sys.executable, '-m', 'spacecraft_nodes.cli']

_started: list['GraphProcess'] = []


class GraphProcess:
    """``spacecraft <args>``; its stderr lines are collected by a thread (``lines``)."""

    def __init__(self, *args: str, stdout=subprocess.DEVNULL, env=None):
        self.proc = subprocess.Popen(CLI + list(args), stdout=stdout, stderr=subprocess.PIPE,
                                     text=True, env=env)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=lambda: self.lines.extend(iter(self.proc.stderr.readline, '')),
                                        daemon=True)
        self._reader.start()
        _started.append(self)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    @property
    def stderr(self) -> str:
        return ''.join(self.lines)

    def wait_for(self, text: str, timeout_s: float = 90.0) -> None:
        """Until a stderr line contains ``text``; fails with the whole stderr otherwise."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not any(text in ln for ln in self.lines):
            if not self.alive():
                self._reader.join(timeout=10)
                break
            time.sleep(0.05)
        assert any(text in ln for ln in self.lines), self.stderr

    def interrupt(self) -> None:
        """Ctrl-C, as a user would (the run closes its bag and exits 130)."""
        if self.alive():
            self.proc.send_signal(signal.SIGINT)

    def finish(self, timeout_s: float = 90.0) -> int:
        """Wait for the process to end by itself; return its exit code."""
        self.proc.wait(timeout=timeout_s)
        self._reader.join(timeout=10)
        return self.proc.returncode

    def end(self, timeout_s: float = 60.0) -> None:
        """Ctrl-C, then SIGKILL if it has not ended within ``timeout_s`` (idempotent)."""
        if self.alive():
            self.interrupt()
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=30)
        self._reader.join(timeout=10)
        if not self._reader.is_alive():     # the reader owns stderr until it has read it all
            for stream in (self.proc.stdout, self.proc.stderr):
                if stream is not None:
                    stream.close()

    def child(self, module: str) -> int:
        """The pid of the orchestrator's child process running ``module``."""
        out = subprocess.run(['pgrep', '-P', str(self.proc.pid), '-f', module], capture_output=True, text=True)
        return int(out.stdout.split()[0])


def started() -> frozenset:
    return frozenset(map(id, _started))


def end_all(keep: frozenset = frozenset()) -> None:
    """End every registered process but those in ``keep`` (ids from :func:`started`)."""
    for g in [g for g in _started if id(g) not in keep]:
        g.end()
        _started.remove(g)
