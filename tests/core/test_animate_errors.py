"""Bad input to `stillwave animate`, end to end: a one-line refusal, a non-zero exit, no traceback,
and nothing left behind."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image


def _run(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "stillwave", "animate", *map(str, args)], capture_output=True, text=True, timeout=timeout)


def _assert_refused(r, out: Path):
    assert r.returncode != 0
    assert "Traceback" not in r.stderr, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(errors) == 1, r.stderr
    assert not out.exists() or not any(out.iterdir()), sorted(os.listdir(out))


def _bomb(path: Path):
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 60000, 60000, 8, 2, 0, 0, 0)) + chunk(b"IEND", b""))


@pytest.mark.parametrize("kind", ["missing", "directory", "empty", "text", "truncated", "1x1", "8x8", "bomb"])
def test_bad_photos_are_refused(tmp_path, kind):
    p = tmp_path / "in.jpg"
    if kind == "directory":
        p = tmp_path / "adir"
        p.mkdir()
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind == "text":
        p.write_text("not an image")
    elif kind == "truncated":
        rng = np.random.default_rng(0)
        Image.fromarray(rng.integers(0, 255, (300, 300, 3), dtype=np.uint8)).save(p, quality=90)
        p.write_bytes(p.read_bytes()[:2000])
    elif kind in ("1x1", "8x8"):
        n = int(kind[0])
        Image.fromarray(np.zeros((n, n, 3), np.uint8)).save(p)
    elif kind == "bomb":
        p = tmp_path / "bomb.png"
        _bomb(p)
    out = tmp_path / "out"
    _assert_refused(_run(p, "-o", out), out)


def test_no_water_is_refused(tmp_path):
    Image.fromarray(np.full((64, 96, 3), 120, np.uint8)).save(tmp_path / "p.png")
    Image.fromarray(np.zeros((64, 96), np.uint8)).save(tmp_path / "m.png")
    out = tmp_path / "out"
    r = _run(tmp_path / "p.png", "-o", out, "--mask", tmp_path / "m.png")
    _assert_refused(r, out)
    assert "no water" in r.stderr


def test_existing_output_needs_force_or_resume(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    Image.fromarray(np.full((64, 96, 3), 120, np.uint8)).save(tmp_path / "p.png")
    r = _run(tmp_path / "p.png", "-o", out)
    assert r.returncode != 0 and "--force" in r.stderr and "Traceback" not in r.stderr
    assert (out / "keep.txt").read_text() == "mine"


def _mount_tmpfs(path: Path, opts: str) -> bool:
    path.mkdir(exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True)
    return r.returncode == 0


@pytest.mark.parametrize("opts,what", [("size=64k", "full disk"), ("ro,size=1m", "read-only folder")])
def test_unwritable_or_full_output(tmp_path, opts, what):
    mnt = tmp_path / "mnt"
    if not _mount_tmpfs(mnt, opts):
        pytest.skip(f"cannot mount a tmpfs here to simulate a {what}")
    try:
        rng = np.random.default_rng(0)
        Image.fromarray(rng.integers(0, 255, (400, 600, 3), dtype=np.uint8)).save(tmp_path / "p.png")
        out = mnt / "out"
        r = _run(tmp_path / "p.png", "-o", out)
        assert r.returncode != 0 and "Traceback" not in r.stderr, r.stderr
        assert len([ln for ln in r.stderr.splitlines() if "error" in ln]) == 1, r.stderr
        assert not out.exists() or not any(out.iterdir())
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)
