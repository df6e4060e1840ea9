"""Local workers: N long-lived processes (spawned, not forked: torch and numba hold threads),
each working on one photo at a time, so the batch knows which photo a dead worker had.

A worker that dies (killed, out of memory, a crash in native code) costs its photo one attempt:
the photo is tried again in a fresh worker up to ``retries`` times, then recorded as failed; the
other workers go on. Ctrl-C / SIGTERM of the batch sends SIGTERM to the busy workers, whose
`animate` stops as on Ctrl-C (finished stages kept, atomic files), and their records come back
as interrupted. A worker whose batch died (SIGKILL) notices within a second and stops the same
way, so no orphan keeps writing (or holding a scene's lock).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from collections import deque
from multiprocessing.connection import wait
from typing import Callable

from .task import limit_threads, run_task

__all__ = ["run_local", "died_record"]

#: Seconds the busy workers get to save their work after an interruption.
STOP_SECONDS = 30.0


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _watch_parent(ppid: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != ppid:  # the batch is gone: stop as on SIGTERM, and go
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(STOP_SECONDS)
            os._exit(1)


def _worker_main(conn, threads: int, ppid: int) -> None:
    os.environ["TQDM_DISABLE"] = "1"  # no progress bars of the stages in the batch's terminal (read on import)
    limit_threads(threads)  # before torch and numba are imported: their pools take the limit
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a terminal's Ctrl-C reaches the batch, which stops us
    signal.signal(signal.SIGTERM, _interrupt)
    threading.Thread(target=_watch_parent, args=(ppid,), daemon=True).start()
    try:
        while True:
            task = conn.recv()
            if task is None:
                break
            rec = run_task(task)
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})  # a record is sent whole
            try:
                conn.send(rec)
            finally:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    except (KeyboardInterrupt, EOFError, OSError):
        pass


def died_record(task: dict, how: str) -> dict:
    rec = dict(task["record"])
    rec.update(status="failed", error_type="WorkerDied",
               error=f"its worker process died ({how}) in each of {rec['attempts']} attempts: a photo too large "
                     "for this machine's memory? (try fewer --workers, or a smaller photo)")
    return rec


def _how(exitcode: int | None) -> str:
    if exitcode is None:
        return "no exit code"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"{name}" + (", out of memory?" if -exitcode == signal.SIGKILL else "")
    return f"exit code {exitcode}"


class _Worker:
    def __init__(self, ctx, threads: int) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, threads, os.getpid()), daemon=True,
                                name="stillwave-batch-worker")
        self.proc.start()
        child.close()
        self.task: dict | None = None

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass


def run_local(tasks: list[dict], *, workers: int, threads: int, retries: int,
              on_start: Callable[[dict], None], on_record: Callable[[dict], None],
              say: Callable[[str], None] = lambda _m: None, tick: Callable[[], None] = lambda: None) -> None:
    """Run ``tasks`` on ``workers`` processes of ``threads`` threads; ``on_start(task)`` when a
    photo is handed to a worker, ``on_record(record)`` when its record is final, ``tick()`` at least
    once a second (the batch writes what it put off). KeyboardInterrupt
    after the busy workers were stopped and their records delivered."""
    ctx = mp.get_context("spawn")
    queue = deque(tasks)
    pool: list[_Worker] = []
    try:
        while queue or any(w.task for w in pool):
            while queue:
                idle = next((w for w in pool if w.task is None), None)
                if idle is None and len(pool) < workers:
                    idle = _Worker(ctx, threads)
                    pool.append(idle)
                if idle is None:
                    break
                task = queue.popleft()
                task["record"]["attempts"] = task["record"].get("attempts", 0) + 1
                idle.conn.send(task)
                idle.task = task
                on_start(task)
            busy = [w for w in pool if w.task]
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=1.0))
            tick()
            for w in busy:
                if w.conn not in ready and w.proc.sentinel not in ready:
                    continue
                rec = None
                try:
                    if w.conn.poll():
                        rec = w.conn.recv()
                except (EOFError, OSError):
                    rec = None
                task, w.task = w.task, None
                if rec is not None:
                    on_record(rec)
                    continue
                w.proc.join(timeout=5)
                how = _how(w.proc.exitcode)
                pool.remove(w)
                if task["record"]["attempts"] <= retries:
                    say(f"worker of {task['record']['scene']} died ({how}); trying it again")
                    task["record"]["status"] = "pending"
                    queue.appendleft(task)
                else:
                    on_record(died_record(task, how))
        for w in pool:
            w.stop()
        for w in pool:
            w.proc.join(timeout=10)
    except KeyboardInterrupt:
        _stop(pool, on_record)
        raise
    finally:
        for w in pool:
            if w.proc.is_alive():
                w.proc.kill()
            w.conn.close()


def _stop(pool: list[_Worker], on_record: Callable[[dict], None]) -> None:
    """Stop the busy workers (SIGTERM: animate keeps its finished stages) and deliver their records."""
    busy = [w for w in pool if w.task]
    for w in pool:
        if w.proc.is_alive():
            os.kill(w.proc.pid, signal.SIGTERM)
    deadline = time.monotonic() + STOP_SECONDS
    try:
        while busy and time.monotonic() < deadline:
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy],
                             timeout=max(0.0, deadline - time.monotonic())))
            for w in list(busy):
                if w.conn in ready or w.proc.sentinel in ready:
                    rec = None
                    try:
                        if w.conn.poll():
                            rec = w.conn.recv()
                    except (EOFError, OSError):
                        pass
                    if rec is None:
                        rec = dict(w.task["record"], status="interrupted", error_type="Interrupted",
                                   error="the batch was stopped")
                    on_record(rec)
                    w.task = None
                    busy.remove(w)
    except KeyboardInterrupt:  # a second Ctrl-C: stop now
        pass
    for w in busy:
        on_record(dict(w.task["record"], status="interrupted", error_type="Interrupted", error="the batch was stopped"))
        w.task = None
