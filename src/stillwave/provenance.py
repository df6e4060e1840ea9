"""Provenance helpers: what a file is (sha256) and which code made it (git commit)."""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

__all__ = ["sha256_file", "sha256_bytes", "git_commit", "git_label"]


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def git_commit(*paths: str | Path, cwd: str | Path | None = None) -> tuple[str, bool]:
    """(commit, dirty) of the git checkout around ``cwd`` (default: this package's folder).

    ``dirty``: whether tracked files under ``paths`` (all tracked files when none are given) differ
    from HEAD. ("unknown", False) outside a checkout or without git.
    """
    where = Path(cwd) if cwd is not None else Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", *map(str, paths)], cwd=where,
                                capture_output=True, text=True, timeout=10, check=True).stdout
        return head, bool(status.strip())
    except (OSError, subprocess.SubprocessError):
        return "unknown", False


def git_label(*paths: str | Path, cwd: str | Path | None = None) -> str:
    """The commit, with "+dirty(PATHS)" when those paths differ from it: for a provenance record."""
    commit, dirty = git_commit(*paths, cwd=cwd)
    return commit + (f"+dirty({','.join(map(str, paths)) or '.'})" if dirty else "")
