"""Benchmark helpers: machine metadata, timing with warm-up and medians, the last-line JSON."""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SHARED = (REPO / ".." / "shared").resolve()


def machine() -> dict:
    info = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "load_avg_at_start": os.getloadavg(),
    }
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import numba
        import numpy

        info["numba"] = numba.__version__
        info["numba_threads"] = numba.get_num_threads()
        info["numpy"] = numpy.__version__
    except ImportError:
        pass
    return info


def timed(fn, *, warmup: int = 1, runs: int = 5) -> dict:
    for _ in range(warmup):
        fn()
    ts, cs = [], []
    for _ in range(runs):
        t = time.perf_counter()
        c = time.process_time()
        fn()
        ts.append(time.perf_counter() - t)
        cs.append(time.process_time() - c)
    # cpu_s (all threads of this process) is robust to other work on the machine; wall is not
    return {
        "median_s": statistics.median(ts), "min_s": min(ts), "max_s": max(ts),
        "median_cpu_s": statistics.median(cs), "runs": runs,
    }


def emit(result: dict, name: str) -> None:
    out = REPO / "bench" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result))
    sys.stdout.flush()
