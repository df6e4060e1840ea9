"""`stillwave batch`'s own settings (the per-photo ones are stillwave.AnimateSettings')."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..options import Validated, setting

__all__ = ["BatchSettings", "ANIMATE_FIELDS", "cpu_count", "memory_mb", "WORKER_MB"]

#: The memory a worker is planned with (MB): the peak resident memory of one `animate` of a
#: 12-Mpx photo is about 1.5 GB (segmenting it: 1.04 GB, README's figures; docs/BATCH.md), with room.
WORKER_MB = 2048

#: The AnimateSettings fields a batch passes to every photo: the others (a mask, beach balls at
#: photo points) belong to one photo, and every photo resumes (``resume``) unless ``force``.
ANIMATE_FIELDS = ("seed", "budget_seconds", "max_evals", "size", "seconds", "fps", "sets", "viewer", "force")


def cpu_count() -> int:
    """The cores this process may run on (its affinity mask; a container's limit shows there)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def memory_mb() -> float | None:
    """The memory this process may use (MB): the cgroup's limit where there is one, else the
    machine's; None where neither can be read."""
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit.isdigit():
            return int(limit) / 2**20
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return None


@dataclass(frozen=True)
class BatchSettings(Validated):
    """How a batch runs its photos (the defaults are `stillwave batch`'s)."""

    workers: int = setting(0, metavar="N", help_default=False)
    """photos worked on at once, each in its own process (0: one per core, fewer where the memory
    would not hold them: 2 GB each)"""
    threads: int = setting(0, metavar="N", help_default=False)
    """threads per worker (0: the cores / workers, at least 1; with --ray: 1, the CPUs each task
    declares), so that the workers do not oversubscribe the cores"""
    ray: str | None = setting(None, metavar="ADDRESS")
    """run each photo as a task on a Ray cluster at ADDRESS (auto, HOST:6379, ray://HOST:10001), or on
    a Ray started here when no ADDRESS is given (pip install "stillwave[ray]"); OUT must be on storage
    every node reaches"""
    retries: int = 2
    """times a photo is retried when its worker process died (killed, out of memory)"""
    retry_failed: bool = False
    """also redo the photos an earlier run refused (they are kept as failed otherwise, unless the
    photo file changed)"""
    gallery: bool = setting(True, flag="--no-gallery")
    """write OUT/index.html, the gallery, and its thumbnails in OUT/_gallery"""

    def validate(self) -> None:
        if self.workers < 0:
            raise InputError(f"--workers must be 0 (automatic) or positive, got {self.workers}")
        if self.threads < 0:
            raise InputError(f"--threads must be 0 (automatic) or positive, got {self.threads}")
        if self.retries < 0:
            raise InputError(f"--retries must be 0 or positive, got {self.retries}")

    def plan(self, n_photos: int) -> tuple[int, int]:
        """(workers, threads per worker) for ``n_photos`` on local workers: workers x threads
        never exceeds the cores (unless asked for)."""
        cores = cpu_count()
        workers = self.workers
        if not workers:  # one a core (bench.batch: 2 workers of 1 thread beat 1 of 2 on 2 cores)
            workers = cores
            mem = memory_mb()
            if mem:
                workers = max(1, min(workers, int(0.8 * mem // WORKER_MB)))
        workers = max(1, min(workers, n_photos)) if n_photos else workers
        threads = self.threads or max(1, cores // workers)
        return workers, threads
