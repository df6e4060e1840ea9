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
#: the development share (photos, the authors' demo scenes, models): $STILLWAVE_SHARED, else ../shared
SHARED = Path(os.environ.get("STILLWAVE_SHARED", REPO / ".." / "shared")).resolve()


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
    runs = max(int(runs), MIN_RUNS)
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


#: the fewest runs behind any figure a bench reports (no single-run or median-of-2 figures)
MIN_RUNS = 3


def spread(values) -> dict:
    """Median and spread of repeated measurements: {median, min, max, rel_spread, n, values}.

    rel_spread = (max - min) / median. Refuses fewer than MIN_RUNS values: a figure needs its spread."""
    vals = [float(v) for v in values]
    if len(vals) < MIN_RUNS:
        raise ValueError(f"{len(vals)} run(s): a reported figure needs at least {MIN_RUNS}")
    med = statistics.median(vals)
    return {"median": med, "min": min(vals), "max": max(vals),
            "rel_spread": (max(vals) - min(vals)) / med if med else None, "n": len(vals), "values": vals}


def repeat(fn, runs: int = MIN_RUNS) -> list:
    """fn() called ``runs`` times (at least MIN_RUNS); its results in order."""
    return [fn() for _ in range(max(int(runs), MIN_RUNS))]


def peak_rss_mb() -> float:
    """This process's peak resident memory (MB). VmHWM, not ru_maxrss: Linux carries ru_maxrss
    over exec, so a child started from a large parent would report the parent's peak."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def crop_resize(src: Path, size: tuple[int, int], out: Path) -> None:
    """The image ``src`` centre-cropped to the aspect of ``size``, resized to it, saved as ``out``
    (JPEG quality 92): the benches' input photos."""
    from PIL import Image

    im = Image.open(src).convert("RGB")
    w, h = im.size
    aspect = size[0] / size[1]
    if w / h > aspect:
        nw = int(h * aspect)
        im = im.crop(((w - nw) // 2, 0, (w - nw) // 2 + nw, h))
    elif w / h < aspect:
        nh = int(w / aspect)
        im = im.crop((0, (h - nh) // 2, w, (h - nh) // 2 + nh))
    im.resize(size, Image.LANCZOS).save(out, quality=92)


def emit(result: dict, name: str, path: Path | None = None) -> None:
    """``result`` written to ``path`` (default bench/results/NAME.json) and printed as one JSON
    line, the last one the bench prints."""
    path = Path(path) if path is not None else REPO / "bench" / "results" / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result))
    sys.stdout.flush()
