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


def _limit_file_size(nbytes: int):
    """preexec_fn: every file the child writes stops at ``nbytes`` (EFBIG, as a full disk would
    stop it with ENOSPC); needs no privileges, and holds for root too."""
    import resource

    def fn():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))

    return fn


def _without_dac_override():
    """preexec_fn for root, who ignores directory permissions: drop CAP_DAC_OVERRIDE and
    CAP_DAC_READ_SEARCH from the child's bounding set (prctl PR_CAPBSET_DROP), so that at exec it
    keeps uid 0 (and can read root's own 0700 files, such as the interpreter) but obeys a 0555
    folder. Linux only."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)

    def fn():
        for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
            if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
                os._exit(97)

    return fn


@pytest.mark.parametrize("what", ["full disk", "read-only folder"])
def test_unwritable_or_full_output(tmp_path, what):
    import shutil

    base = tmp_path / "w"
    base.mkdir()
    try:
        rng = np.random.default_rng(0)
        Image.fromarray(rng.integers(0, 255, (400, 600, 3), dtype=np.uint8)).save(base / "p.png")
        parent = base / "mnt"
        parent.mkdir()
        out = parent / "out"
        if what == "full disk":
            pre = _limit_file_size(64 * 1024)
        else:
            os.chmod(parent, 0o555)
            pre = _without_dac_override() if os.geteuid() == 0 else None
        r = subprocess.run([sys.executable, "-m", "stillwave", "animate", str(base / "p.png"), "-o", str(out)],
                           capture_output=True, text=True, timeout=300, preexec_fn=pre)
        assert r.returncode != 0 and "Traceback" not in r.stderr, r.stderr
        assert len([ln for ln in r.stderr.splitlines() if "error" in ln]) == 1, r.stderr
        assert not out.exists() or not any(out.iterdir()), sorted(os.listdir(out))
        if what == "read-only folder":
            assert not out.exists() and "permission" in r.stderr.lower(), r.stderr
        else:
            assert "too large" in r.stderr.lower() or "disk full" in r.stderr.lower() or "no space" in r.stderr.lower(), r.stderr
    finally:
        for d, _, _ in os.walk(base):
            os.chmod(d, 0o755)
        shutil.rmtree(base, ignore_errors=True)
