"""Ray: one task per photo, declaring its CPUs and memory, retried when its worker died.

The task is task.run_task, the very function local workers run: the same photo and settings
give the same files. ``ray.init`` connects to ADDRESS (or starts a Ray here when none is given,
or uses the one the caller started); the scene folders are written where OUT is, so every node
must reach OUT at the same path (a shared file system: NFS, CephFS, Lustre, a cloud vendor's
file store). ``max_retries``: Ray reruns a task whose worker process or node died; the photo's
`animate` then resumes its finished stages (they were written atomically to OUT), and the dead
run's scene lock is taken over (a kernel lock, dropped with its process: on NFS, when the
server's lease of the dead node runs out). An interruption cancels the tasks (KeyboardInterrupt
inside them: `animate` keeps what it finished).
"""

from __future__ import annotations

import time
from typing import Callable

from .settings import WORKER_MB
from .task import THREAD_VARIABLES, run_task

__all__ = ["run_ray", "ray_available"]

#: Seconds the cancelled tasks get to save their work after an interruption.
STOP_SECONDS = 30.0


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def _import_ray():
    from ..errors import InputError

    try:
        import ray
    except ImportError:
        raise InputError('--ray needs Ray: pip install "stillwave[ray]"') from None
    return ray


def run_ray(tasks: list[dict], *, address: str | None, threads: int, retries: int,
            on_start: Callable[[dict], None], on_record: Callable[[dict], None],
            tick: Callable[[], None] = lambda: None) -> None:
    """Run ``tasks`` as Ray tasks of ``threads`` CPUs each (see the module's docstring)."""
    ray = _import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=None if address in (None, "", "local") else address, include_dashboard=False,
                 logging_level="warning", log_to_driver=False)
    try:
        # the workers' libraries read these when they are imported: a worker's pools fit its task's CPUs
        env = {**{k: str(threads) for k in THREAD_VARIABLES}, "TQDM_DISABLE": "1"}
        # and its memory: Ray then runs no more photos on a node than its memory holds (never more
        # than the largest node has, or a task would wait for ever)
        largest = max((n.get("Resources", {}).get("memory", 0.0) for n in ray.nodes() if n.get("Alive")), default=0.0)
        memory = int(min(WORKER_MB * 2**20, largest)) if largest else None
        remote = ray.remote(num_cpus=threads, memory=memory, max_retries=retries, retry_exceptions=False,
                            runtime_env={"env_vars": env})(run_task)
        refs = {}
        for t in tasks:
            t["record"]["attempts"] = 1
            refs[remote.remote(t)] = t
            on_start(t)
        try:
            while refs:
                done, _ = ray.wait(list(refs), num_returns=1, timeout=1.0)
                for ref in done:
                    on_record(_result(ray, ref, refs.pop(ref)))
                tick()
        except KeyboardInterrupt:
            for ref in refs:
                ray.cancel(ref)
            deadline = time.monotonic() + STOP_SECONDS
            try:
                while refs and time.monotonic() < deadline:
                    done, _ = ray.wait(list(refs), num_returns=1, timeout=1.0)
                    for ref in done:
                        on_record(_result(ray, ref, refs.pop(ref), stopped=True))
            except KeyboardInterrupt:
                pass
            for t in refs.values():
                on_record(dict(t["record"], status="interrupted", error_type="Interrupted", error="the batch was stopped"))
            raise
    finally:
        if started_here:
            ray.shutdown()


def _result(ray, ref, task: dict, *, stopped: bool = False) -> dict:
    try:
        return ray.get(ref)
    except ray.exceptions.TaskCancelledError:
        return dict(task["record"], status="interrupted", error_type="Interrupted", error="the batch was stopped")
    except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError, ray.exceptions.OutOfMemoryError) as e:
        rec = dict(task["record"], status="failed", error_type="WorkerDied",
                   error=f"its Ray worker died in each of its attempts: "
                         f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
        return rec
    except ray.exceptions.RayError as e:
        if stopped:
            return dict(task["record"], status="interrupted", error_type="Interrupted", error="the batch was stopped")
        return dict(task["record"], status="failed", error_type=type(e).__name__, error=str(e).splitlines()[0][:500])
