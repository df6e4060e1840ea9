"""The studio's jobs: each is one `python -m stillwave ...` subprocess on one scene.

A job is the CLI itself (`animate PHOTO -o DIR --resume`, `segment DIR --land X,Y`, `render`,
`view`), so the page and the terminal do the same thing, the server's event loop only reads
pipes and files (it answers while a fit runs), and a crash of a stage is that process's exit
code, shown in the page, never the server's. Cancel sends SIGTERM, which stillwave turns into
a clean interrupt (every atomic write removes its temporary file; `--resume` continues).

One job per scene at a time: a second one (another tab, a second studio on the same
workspace) is refused with :class:`Busy`. The lock is an in-process table plus the run guard's
folder lock (_guard.FolderLock) on the scene's ``.studio.lock``, held for the job's life, which a
second server sees too; the job's own stillwave command takes the scene's usual lock.
"""

from __future__ import annotations

import asyncio
import collections
import os
import re
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Busy", "Job", "JobManager"]

LOCK_FILE = ".studio.lock"
_PERCENT = re.compile(r"(\d{1,3})%\|")
_SECONDS = re.compile(r"(\d+(?:\.\d+)?)/(\d+(?:\.\d+)?) s\b")
_ERROR = re.compile(r"^stillwave \w+: (?:error: )?(.*)$")


class Busy(Exception):
    """The scene already has a job."""


@dataclass
class Job:
    """One subprocess on one scene and what the page shows of it."""

    scene: str
    kind: str
    argv: list[str]
    stage_names: tuple[str, ...] = ()
    output: str | None = None
    id: int = 0
    state: str = "starting"  # starting, running, done, failed, cancelled
    started: float = field(default_factory=time.time)
    ended: float | None = None
    rc: int | None = None
    message: str = ""
    error: str = ""
    progress: float | None = None
    stages: dict = field(default_factory=dict)
    lines: collections.deque = field(default_factory=lambda: collections.deque(maxlen=60))
    proc: asyncio.subprocess.Process | None = None
    cancel_requested: bool = False
    _stage: str | None = None

    def __post_init__(self) -> None:
        for s in self.stage_names:
            self.stages[s] = {"state": "waiting", "seconds": None, "note": ""}

    # --- what the subprocess says ------------------------------------------------------------
    def _finish_stage(self, state: str | None = None) -> None:
        st = self.stages.get(self._stage) if self._stage else None
        if st and st["state"] == "running":
            st["state"] = state or ("kept" if st.get("kept") else "done")
            st["seconds"] = round(time.time() - st["t0"], 1)

    def feed(self, line: str) -> None:
        line = line.rstrip()
        if not line.strip():
            return
        from ..animation import BANNER_RE  # lazily: the server starts without the renderer

        m = BANNER_RE.match(line)
        if m and m.group(3) in self.stages:
            self._finish_stage()
            self._stage = m.group(3)
            self.stages[self._stage].update(state="running", t0=time.time(), note=m.group(4)[:120])
            self.progress = None
            self.message = f"{self._stage}: {m.group(4)}"
        elif line.startswith("  kept") and self._stage:
            self.stages[self._stage]["kept"] = True
            self.stages[self._stage]["note"] = line.strip()
        pm, sm = _PERCENT.search(line), _SECONDS.search(line)
        if pm:
            self.progress = min(1.0, int(pm.group(1)) / 100)
        elif sm and float(sm.group(2)) > 0:
            self.progress = min(1.0, float(sm.group(1)) / float(sm.group(2)))
        if pm or sm:  # a progress bar's redraw: keep only its latest state in the log
            if self.lines and (_PERCENT.search(self.lines[-1]) or _SECONDS.search(self.lines[-1])):
                self.lines.pop()
        else:
            em = _ERROR.match(line)
            if em and "interrupted" not in line:
                self.error = (self.error + "\n" if self.error else "") + em.group(1)
            elif not m:
                self.message = line.strip()[:200]
        self.lines.append(line[:300])

    def view(self) -> dict:
        """The job as the page's events carry it."""
        now = self.ended or time.time()
        stages = {}
        for k, v in self.stages.items():
            sec = v["seconds"] if v["seconds"] is not None else (round(now - v["t0"], 1) if "t0" in v else None)
            stages[k] = {"state": v["state"], "seconds": sec, "note": v.get("note", "")}
        return {"id": self.id, "kind": self.kind, "state": self.state, "started": self.started, "ended": self.ended,
                "seconds": round(now - self.started, 1), "rc": self.rc, "message": self.message, "error": self.error,
                "progress": self.progress, "stages": stages, "log": list(self.lines)[-12:], "output": self.output,
                "command": " ".join(["stillwave", *self.argv[3:]])}


class JobManager:
    """The running and the last job of each scene."""

    def __init__(self, workspace: Path, *, nice: int = 5) -> None:
        self.workspace = workspace
        self.nice = nice
        self.jobs: dict[str, Job] = {}
        self._locks: dict = {}  # scene -> its held _guard.FolderLock
        self._tasks: set[asyncio.Task] = set()
        self._next = 1

    def current(self, scene: str) -> Job | None:
        return self.jobs.get(scene)

    def running(self, scene: str) -> Job | None:
        j = self.jobs.get(scene)
        return j if j is not None and j.state in ("starting", "running") else None

    def _lock(self, scene: str, d: Path) -> None:
        from .._guard import FolderLock
        from ..errors import FolderLocked

        try:
            self._locks[scene] = FolderLock(d, command="stillwave studio", name=LOCK_FILE).acquire()
        except FolderLocked:
            raise Busy(f"the scene {scene!r} is busy: another studio is running a job on it") from None

    def _unlock(self, scene: str) -> None:
        lock = self._locks.pop(scene, None)
        if lock is not None:
            lock.release()

    def start(self, scene: str, d: Path, kind: str, args: list[str], *, stage_names=(), output: str | None = None) -> Job:
        """Start ``stillwave ARGS...`` on scene ``scene`` (folder ``d``); Busy if it has a job."""
        j = self.running(scene)
        if j is not None:
            what = f"'{j.kind}' is running" + (f" ({j.message})" if j.message else "")
            raise Busy(f"the scene {scene!r} is busy: {what}, perhaps from another tab. Wait for it or cancel it.")
        self._lock(scene, d)
        job = Job(scene=scene, kind=kind, argv=[sys.executable, "-m", "stillwave", *args],
                  stage_names=tuple(stage_names), output=output, id=self._next)
        self._next += 1
        self.jobs[scene] = job
        task = asyncio.get_running_loop().create_task(self._run(job))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
        return job

    async def _run(self, job: Job) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "COLUMNS": "100"}
        nice = self.nice

        def lower_priority() -> None:  # the server stays ahead of the stages for the CPU
            try:
                os.nice(nice)
            except OSError:
                pass

        try:
            job.proc = await asyncio.create_subprocess_exec(
                *job.argv, stdin=asyncio.subprocess.DEVNULL, stdout=asyncio.subprocess.PIPE,
                stderr=asyncio.subprocess.PIPE, env=env, start_new_session=True, preexec_fn=lower_priority)
        except OSError as e:
            job.state, job.error, job.ended = "failed", f"could not start the job: {e}", time.time()
            self._unlock(job.scene)
            return
        job.state = "running"
        if job.cancel_requested:
            self._signal(job)

        async def pump(stream: asyncio.StreamReader, feed: bool) -> None:
            buf = ""
            while True:
                chunk = await stream.read(4096)
                if not chunk:
                    break
                buf += chunk.decode("utf-8", "replace")
                parts = re.split(r"[\r\n]", buf)
                buf = parts.pop()
                for part in parts:
                    if feed:
                        job.feed(part)
            if buf and feed:
                job.feed(buf)

        try:
            await asyncio.gather(pump(job.proc.stdout, False), pump(job.proc.stderr, True))
            job.rc = await job.proc.wait()
        finally:
            job.ended = time.time()
            if job.rc == 0:
                job._finish_stage()
                job.state, job.progress = "done", 1.0
                job.message = "finished"
            elif job.cancel_requested or job.rc in (130, -signal.SIGTERM):
                job._finish_stage("cancelled")
                job.state = "cancelled"
                job.message = "cancelled; what was finished is kept (Animate continues it)"
            else:
                job._finish_stage("failed")
                job.state = "failed"
                if not job.error:
                    tail = [ln for ln in job.lines if ln.strip()][-3:]
                    job.error = f"the job stopped (exit code {job.rc})" + (": " + " / ".join(tail) if tail else "")
            for st in job.stages.values():
                if st["state"] == "running":
                    st["state"] = job.state
            self._unlock(job.scene)

    def _signal(self, job: Job) -> None:
        if job.proc is not None and job.proc.returncode is None:
            try:
                job.proc.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                pass

    def cancel(self, scene: str) -> Job | None:
        """SIGTERM the scene's job (a clean interrupt); None if it has none running."""
        job = self.running(scene)
        if job is None:
            return None
        job.cancel_requested = True
        job.message = "cancelling..."
        self._signal(job)
        return job

    async def shutdown(self, wait: float = 8.0) -> None:
        """Interrupt every job and wait for them a little (the server is stopping)."""
        for name in list(self.jobs):
            self.cancel(name)
        if self._tasks:
            _, pending = await asyncio.wait(list(self._tasks), timeout=wait)
            for t in pending:
                job = next((j for j in self.jobs.values() if j.proc is not None and j.proc.returncode is None), None)
                if job is not None and job.proc is not None:
                    job.proc.kill()
                t.cancel()
