"""Fixtures for the studio's tests: one `stillwave studio` server (a real subprocess, uvicorn on
127.0.0.1) on a temporary workspace with small settings, and Debian's headless chromium.

The settings make a whole run of the bundled example take seconds: a fit of 8 evaluations (its
budget, 20 s, is only a cap, so that a loaded machine still gets them), a 1-s 160x100 loop at 4
fps. The upload limit is small (0.5 MB) so an oversized upload is cheap to make. Screenshots go
to $STILLWAVE_STUDIO_SHOTS when it is set.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest


SMALL = ["--budget-seconds", "20", "--max-evals", "8", "--size", "160x100", "--seconds", "1", "--fps", "4",
         "--max-upload-mb", "0.5"]


class Server:
    def __init__(self, workspace: Path):
        self.workspace = workspace
        self.proc = subprocess.Popen([sys.executable, "-m", "stillwave", "studio", "--workspace", str(workspace),
                                      "--no-browser", *SMALL], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"(http://127\.0\.0\.1:(\d+))/\?token=([\w-]+)", line)
        if not m:
            self.proc.kill()
            raise RuntimeError(f"the studio did not start: {line!r} {self.proc.stderr.read()[-2000:]}")
        self.base, self.port, self.token = m.group(1), int(m.group(2)), m.group(3)
        self.url = f"{self.base}/?token={self.token}"

    def stop(self) -> None:
        import signal

        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("studio-ws"))
    yield s
    s.stop()


class StudioPage:
    """A studio tab that records every request it makes and every console error; any request
    to another address than the studio's is aborted (and so recorded as outside)."""

    def __init__(self, browser, server: Server, hash_: str = "", query: str = ""):
        self.context = browser.new_context(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
        self.page = self.context.new_page()
        self.requests: list[str] = []
        self.outside: list[str] = []
        self.errors: list[str] = []
        self.closed = False
        # an API refusal the page shows (a 4xx answer) is expected; any other console error is not
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" and not re.search(
            r"Failed to load resource: the server responded with a status of 4\d\d", m.text) else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("request", lambda r: self.requests.append(r.url))

        def route(r):
            u = r.request.url
            if u.startswith(server.base + "/") or u.startswith(("data:", "blob:")):
                r.continue_()
            else:
                self.outside.append(u)
                r.abort()

        self.context.route("**/*", route)
        self.page.goto(server.url + query + hash_)
        self.page.wait_for_selector("body[data-ready='1']", timeout=30_000)

    def shot(self, name: str) -> None:
        d = os.environ.get("STILLWAVE_STUDIO_SHOTS")
        if d:
            Path(d).mkdir(parents=True, exist_ok=True)
            try:  # a picture to look at, not a check: a slow one (a loaded machine) is skipped
                self.page.screenshot(path=str(Path(d) / f"{name}.png"), full_page=True, timeout=20_000)
            except Exception as e:  # noqa: BLE001
                print(f"screenshot {name} skipped: {e}")

    def snap(self) -> dict:
        return self.page.evaluate("window.STUDIO.snap")

    def job_id(self) -> int:
        """The id of the scene's latest job (0 for none): wait_job(..., after=) waits for a newer one."""
        s = self.snap()
        return (s.get("job") or {}).get("id", 0) if s else 0

    def wait_job(self, kind: str, timeout: float = 120, states=("done",), after: int = 0) -> dict:
        t0 = time.time()
        while time.time() - t0 < timeout:
            s = self.snap()
            j = s and s.get("job")
            if j and j["kind"] == kind and j["id"] > after and j["state"] in ("done", "failed", "cancelled"):
                assert j["state"] in states, f"{kind}: {j['state']}: {j['error']} {j['log']}"
                return j
            self.page.wait_for_timeout(250)
        raise AssertionError(f"{kind} did not finish in {timeout} s: {self.snap().get('job')}")

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.context.close()


@pytest.fixture
def open_studio(browser, server):
    pages = []

    def _open(hash_: str = "", query: str = "") -> StudioPage:
        p = StudioPage(browser, server, hash_, query)
        pages.append(p)
        return p

    yield _open
    for p in pages:
        p.close()
