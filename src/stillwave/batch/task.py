"""One photo of a batch, as a worker runs it: `stillwave.animate` into its scene folder, every
outcome turned into a record (a refusal, an interruption, a bug: never an exception), the
gallery's thumbnails made. The same function runs in a local worker process and in a Ray task.
"""

from __future__ import annotations

import os
import socket
import sys
import time
import traceback
from pathlib import Path

__all__ = ["run_task", "limit_threads", "THREAD_VARIABLES", "new_record"]

#: The environment variables the libraries read for their thread pools, set in each worker
#: before it imports them (torch's OpenMP, MKL, OpenBLAS, numba).
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


def limit_threads(n: int) -> None:
    """This process's libraries use ``n`` threads: the variables for the ones not imported yet,
    the calls for those already imported (a reused Ray worker)."""
    n = max(1, int(n))
    for k in THREAD_VARIABLES:
        os.environ[k] = str(n)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(n)
    if "numba" in sys.modules:
        import numba

        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    if "cv2" in sys.modules:
        sys.modules["cv2"].setNumThreads(n)


def new_record(photo: str, scene: str) -> dict:
    """A photo's record in batch.json (its fields are batch.csv's columns)."""
    return {"photo": photo, "scene": scene, "status": "pending", "error_type": None, "error": None, "stage": None,
            "seconds": None, "stages": {}, "energy": None, "water_fraction": None, "params": None,
            "attempts": 0, "host": None, "pid": None, "finished": None, "photo_stat": None, "settings": None}


def photo_stat(photo: str | Path) -> list | None:
    """(size, mtime_ns) of the photo file: a failed photo is tried again when it changed."""
    try:
        st = Path(photo).stat()
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


def run_task(task: dict) -> dict:
    """Animate one photo (``task``: photo, out, settings, threads, thumbs, record) -> its record."""
    import numpy  # noqa: F401 (the libraries below, with this process's thread limit)
    from ..animation import BANNER_RE, animate
    from ..errors import FolderLocked, Interrupted, StillwaveError
    from .._guard import set_lock_command

    limit_threads(task["threads"])
    set_lock_command(task.get("command", "stillwave batch"))
    rec = dict(task["record"])
    rec.update(status="running", error_type=None, error=None, stage=None, host=socket.gethostname(), pid=os.getpid(),
               photo_stat=photo_stat(task["photo"]))
    marks: list[tuple[str, float]] = []

    def progress(line: str) -> None:
        m = BANNER_RE.match(line)
        if m:
            marks.append((m.group(3), time.perf_counter()))

    t0 = time.perf_counter()
    try:
        res = animate(task["photo"], task["out"], task["settings"], progress=progress)
        summary = res.summary()
        params = res.scene.params()
        rec.update(status="done", stages=summary["stages"], energy=summary["energy"],
                   water_fraction=summary["water_fraction"], params=params[0].to_dict() if params else None)
        if task.get("thumbs"):
            from .gallery import make_thumbs

            try:
                make_thumbs(task["out"], task["thumbs"], rec["scene"])
            except Exception as e:  # a thumbnail is not worth a failed photo
                rec["error"] = f"no thumbnail: {e}"
    except BaseException as e:  # noqa: BLE001 - one photo never stops the batch
        t_end = time.perf_counter()
        rec["stages"] = {name: round(b - a, 2) for (name, a), (_, b) in zip(marks, marks[1:] + [("", t_end)])}
        rec["stage"] = marks[-1][0] if marks else None
        if isinstance(e, FolderLocked):
            status, kind, msg = "locked", "FolderLocked", str(e)
        elif isinstance(e, (Interrupted, KeyboardInterrupt)):
            status, kind, msg = "interrupted", "Interrupted", str(e) or "interrupted"
        elif isinstance(e, StillwaveError):
            status, kind = "failed", type(e).__name__
            msg = "; ".join([str(e), *getattr(e, "__notes__", ())])
        elif isinstance(e, MemoryError):
            status, kind, msg = "failed", "MemoryError", "out of memory (a photo too large for this machine?)"
        elif isinstance(e, Exception):
            status, kind = "failed", "InternalError"
            where = traceback.extract_tb(e.__traceback__)[-1]
            msg = f"{type(e).__name__}: {e} (at {Path(where.filename).name}:{where.lineno}: a bug, please report it)"
        else:  # SystemExit and the like: the worker is going down
            raise
        rec.update(status=status, error_type=kind, error=msg)
    rec["seconds"] = round(time.perf_counter() - t0, 2)
    rec["finished"] = time.time()
    return rec
