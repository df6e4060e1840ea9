"""The batch tests' helpers: photos and settings: small fits (seconds a photo), the bundled example at
320x200, a corrupt file and a photo with no water (uniform grey: the segmenter finds none)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

REPO = Path(__file__).resolve().parents[2]

#: Each photo's settings: a 6-evaluation fit, a 1-s 4-fps 96x64 loop, no viewer. The budget is one that
#: max_evals ends first: on a loaded machine the set-up alone can take 5 s, and a fit that ran out
#: of time before its first evaluation is not the same fit on the local workers and on Ray.
SMALL = dict(budget_seconds=120, max_evals=6, size=(96, 64), seconds=1, fps=4, viewer=False)
#: The same as command-line options.
SMALL_ARGS = ["--budget-seconds", "120", "--max-evals", "6", "--size", "96x64", "--seconds", "1", "--fps", "4",
              "--no-viewer"]


def small_settings(**kw):
    import stillwave

    return stillwave.AnimateSettings(**{**SMALL, **kw})


def lake(path: Path) -> Path:
    """The bundled example, 320x200 (seconds to segment and reflect)."""
    import stillwave

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.open(stillwave.example_photo()).resize((320, 200), Image.LANCZOS).save(path, quality=90)
    return path


def corrupt(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\xff\xd8\xff\xe0" + b"not a jpeg at all" * 20)
    return path


def grey(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.full((64, 96, 3), 128, np.uint8)).save(path)
    return path


def huge(path: Path, side: int = 14000) -> Path:
    """A PNG whose header says side x side (196 Mpx, over stillwave.io.MAX_PIXELS), a few bytes long."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", side, side, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(b"\0" * 100)) + chunk(b"IEND", b""))
    return path


def stillwave_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "stillwave", *args]


def env() -> dict:
    return {**os.environ, "PYTHONPATH": str(REPO / "src"), "PYTHONUNBUFFERED": "1"}


def wait_for(predicate, timeout: float, what: str, proc: subprocess.Popen | None = None, step: float = 0.2):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process ended ({proc.returncode}) before {what}")
        time.sleep(step)
    raise AssertionError(f"timed out waiting for {what}")


def kill(proc: subprocess.Popen, sig=signal.SIGKILL) -> None:
    if proc.poll() is None:
        os.kill(proc.pid, sig)
    proc.wait(timeout=60)
