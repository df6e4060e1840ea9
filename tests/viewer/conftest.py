"""Fixtures for the viewer tests: built pages on disk and one headless Debian chromium.

The browser is Debian's chromium (installed by .ci/run) driven by Python Playwright with
executable_path=/usr/bin/chromium; nothing is downloaded. WebGL2 runs on SwiftShader.
Canvases are small (192x108): the machines have 2 shared cores.
"""

from __future__ import annotations

import base64
from pathlib import Path

import numpy as np
import pytest



class ViewerPage:
    """A loaded viewer page that records console errors and every request it makes."""

    def __init__(self, browser, path: Path, query: str):
        self.page = browser.new_page(viewport={"width": 900, "height": 700})
        self.errors: list[str] = []
        self.requests: list[str] = []
        # console errors fail a test; warnings (e.g. Chrome's "GPU stall due to ReadPixels" when a
        # test reads the frame back) do not
        self.page.on("console", lambda m: self.errors.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.url = path.resolve().as_uri() + "?" + query
        self.page.goto(self.url)
        self.info = self.page.evaluate("SW.ready")

    def eval(self, js: str, arg=None):
        return self.page.evaluate(js, arg) if arg is not None else self.page.evaluate(js)

    def frame(self, t: float | None = None) -> np.ndarray:
        if t is not None:
            self.eval(f"SW.renderAt({t!r})")
        raw = base64.b64decode(self.eval("SW.readPixels()"))
        return np.frombuffer(raw, np.uint8).reshape(self.info["height"], self.info["width"], 3)

    def close(self) -> None:
        self.page.close()


@pytest.fixture
def open_page(browser):
    pages = []

    def _open(path: Path, query: str = "w=192&paused=1"):
        vp = ViewerPage(browser, path, query)
        pages.append(vp)
        return vp

    yield _open
    for p in pages:
        p.close()
