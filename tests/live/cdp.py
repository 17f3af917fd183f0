"""Drive a real headless Chromium over the Chrome DevTools Protocol (a WebSocket), for the tests.

No browser download: the browser is Debian's ``chromium`` package (``scripts/test.sh`` installs it
when missing).  :func:`chromium_path` finds it; :class:`Browser` starts it with
``--remote-debugging-port=0``, reads the port it chose from ``DevToolsActivePort`` in its profile
directory, and talks to the page target with ``Page.*`` / ``Runtime.evaluate`` commands.
"""
from __future__ import annotations

import base64
import contextlib
import itertools
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

__all__ = ['chromium_path', 'Browser']


def chromium_path() -> str | None:
    for name in ('chromium', 'chromium-browser', 'google-chrome'):
        path = shutil.which(name)
        if path:
            return path
    return None


class Browser:
    def __init__(self, executable: str, width: int = 1200, height: int = 1400):
        from websockets.sync.client import connect

        self.profile = tempfile.TemporaryDirectory(prefix='live_chromium_')
        self.proc = subprocess.Popen(
            [executable, '--headless=new', '--no-sandbox', '--disable-gpu', '--no-first-run',
             '--disable-extensions', '--disable-dev-shm-usage', f'--user-data-dir={self.profile.name}',
             f'--window-size={width},{height}', '--remote-debugging-port=0', 'about:blank'],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = Path(self.profile.name) / 'DevToolsActivePort'
        deadline = time.monotonic() + 60
        while not (port_file.exists() and port_file.read_text().strip()):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError('chromium did not open its DevTools port')
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        targets = json.load(urllib.request.urlopen(f'http://127.0.0.1:{port}/json/list', timeout=10))
        page = next(t for t in targets if t['type'] == 'page')
        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(connect(page['webSocketDebuggerUrl'], max_size=None, open_timeout=20))
        self._ids = itertools.count(1)

    def call(self, method: str, **params):
        cid = next(self._ids)
        self.ws.send(json.dumps({'id': cid, 'method': method, 'params': params}))
        while True:
            msg = json.loads(self.ws.recv(timeout=60))
            if msg.get('id') == cid:
                if 'error' in msg:
                    raise RuntimeError(f'{method}: {msg["error"]}')
                return msg.get('result', {})

    def goto(self, url: str) -> None:
        self.call('Page.enable')
        self.call('Page.navigate', url=url)

    def js(self, expression: str):
        out = self.call('Runtime.evaluate', expression=expression, returnByValue=True, awaitPromise=True)
        if 'exceptionDetails' in out:
            raise RuntimeError(f'{expression}: {out["exceptionDetails"].get("text")}')
        return out['result'].get('value')

    def wait_for(self, expression: str, what: str, timeout_s: float = 120.0):
        """Poll ``expression`` until it is truthy (the page's own state); fail naming ``what``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                value = self.js(expression)
            except RuntimeError:
                value = None
            if value:
                return value
            time.sleep(0.2)
        raise AssertionError(f'the page never showed {what} (within {timeout_s:.0f} s)')

    def screenshot(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(self.call('Page.captureScreenshot', format='png')['data']))
        return path

    def close(self) -> None:
        try:
            self._stack.close()
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
            self.profile.cleanup()
