"""Headless Chromium over the DevTools protocol: open a page, run its JavaScript, take a screenshot.

For the viewer's tests and its load-time benchmark (docs/viewer.md). Debian's
`chromium` package is used as installed; nothing is downloaded. The browser
runs with a fresh profile, without network services, and resolves no host
name, so a page that fetches anything fails to get it.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

FLAGS = (
    "--headless",
    "--no-sandbox",  # as root
    "--disable-gpu",
    "--enable-unsafe-swiftshader",  # WebGL in software, for Plotly's 3-D scenes
    "--use-angle=swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--host-resolver-rules=MAP * ~NOTFOUND",  # offline: no host name resolves
    "--hide-scrollbars",
)


def chromium_path() -> str | None:
    """The Chromium executable on PATH (Debian: /usr/bin/chromium), or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


class BrowserError(RuntimeError):
    """Chromium did not start, or a page's script failed."""


class Chromium:
    """A headless Chromium with one page, driven through the DevTools protocol (a context manager).

    width, height : the window in CSS pixels (screenshots have this size)
    """

    def __init__(self, width: int = 1200, height: int = 800, executable: str | None = None, timeout_s: float = 60.0):
        self.width, self.height, self.timeout_s = width, height, timeout_s
        self.executable = executable or chromium_path()
        if self.executable is None:
            raise BrowserError("chromium is not installed (Debian: apt-get install chromium)")
        self._next_id = 0
        self.events: list[str] = []  # DevTools events (their method names) since the last open

    def __enter__(self) -> Chromium:
        from websockets.sync.client import connect

        self._profile = tempfile.mkdtemp(prefix="relscene-chromium-")
        self._proc = subprocess.Popen(
            [self.executable, *FLAGS, f"--user-data-dir={self._profile}", f"--window-size={self.width},{self.height}",
             "--remote-debugging-port=0", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        port_file = Path(self._profile) / "DevToolsActivePort"
        deadline = time.monotonic() + self.timeout_s
        while not port_file.exists() or not port_file.read_text().strip():
            if self._proc.poll() is not None or time.monotonic() > deadline:
                self._stop()
                raise BrowserError(f"chromium did not start ({self.executable})")
            time.sleep(0.05)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=self.timeout_s) as r:
            pages = [t for t in json.load(r) if t["type"] == "page"]
        self._exit = contextlib.ExitStack()
        self._ws = self._exit.enter_context(connect(pages[0]["webSocketDebuggerUrl"], max_size=None, open_timeout=self.timeout_s))
        self.call("Page.enable")
        self.call("Runtime.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=self.width, height=self.height, deviceScaleFactor=1, mobile=False)
        return self

    def __exit__(self, *exc) -> None:
        try:
            self._exit.close()
        finally:
            self._stop()

    def _stop(self) -> None:
        self._proc.terminate()
        try:
            self._proc.wait(10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        shutil.rmtree(self._profile, ignore_errors=True)

    def call(self, method: str, **params) -> dict:
        """Send one DevTools command and return its result (the events that arrive meanwhile are kept in self.events)."""
        self._next_id += 1
        self._ws.send(json.dumps({"id": self._next_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self._ws.recv(timeout=self.timeout_s))
            if msg.get("id") == self._next_id:
                if "error" in msg:
                    raise BrowserError(f"{method}: {msg['error'].get('message')}")
                return msg.get("result", {})
            if "method" in msg:
                self.events.append(msg["method"])

    def open(self, path: str | os.PathLike) -> None:
        """Navigate to a local file by its file:// URL and wait for its load event (its scripts have run)."""
        path = Path(path).resolve()
        if not path.is_file():
            raise BrowserError(f"{path}: no such file")
        self.events = []
        self.call("Page.navigate", url=path.as_uri())
        while "Page.loadEventFired" not in self.events:
            msg = json.loads(self._ws.recv(timeout=self.timeout_s))
            if "method" in msg:
                self.events.append(msg["method"])

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (a promise is awaited); BrowserError if it throws."""
        r = self.call("Runtime.evaluate", expression=expression, awaitPromise=True, returnByValue=True, timeout=self.timeout_s * 1000)
        if "exceptionDetails" in r:
            d = r["exceptionDetails"]
            raise BrowserError(f"script failed: {d.get('exception', {}).get('description') or d.get('text')}")
        return r["result"].get("value")

    def wait_for(self, condition: str, poll_ms: int = 20) -> float:
        """Wait until a JavaScript condition holds in the page; the page's clock then (ms since its navigation began)."""
        return self.evaluate(
            "new Promise(function (resolve, reject) {"
            f" var until = performance.now() + {self.timeout_s * 1000:.0f};"
            " (function poll() {"
            f"  var ok = false; try {{ ok = !!({condition}); }} catch (e) {{}}"
            "   if (ok) resolve(performance.now());"
            "   else if (performance.now() > until) reject(new Error('timed out waiting for the page'));"
            f"  else setTimeout(poll, {poll_ms});"
            " })(); })"
        )

    def screenshot(self, path: str | os.PathLike) -> None:
        """A PNG of the window."""
        data = self.call("Page.captureScreenshot", format="png")["data"]
        Path(path).write_bytes(base64.b64decode(data))
