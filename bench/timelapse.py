"""Benchmark of `stillwave timelapse`: 4 looks of a 1920x1080 photo, 30-s fits each.

    python -m bench.timelapse [--runs 3] [--budget-seconds 30] [--warmup 1]   # one JSON object as its last line

The photo: a development photo from ../shared (the authors' 8_3 when present: their org1.jpg
resized to 1920x1080, read only, never copied), else the bundled example resized; the looks: the
photo and three presets (golden-hour, dusk, night). Every stage is included and timed by the
command's own summary: scene, segmentation (once), per look the recolouring, the reflection
network and the fit, the median and colour re-solve, the cross-faded video (640x360, 4 s per
look at 30 fps: 480 frames; --video-size) and the viewer. Each run is a fresh process and
folder, run --runs times (at least 3) through _common.repeat; the figure is the median with its
spread. A warm-up run first (not counted; --warmup 0 to skip) fills numba's cache and the page
cache (weights, the photo): it runs every stage the same way, with --warmup-budget-seconds (5)
fits, since the length of its search does not matter. Peak memory: each run's VmHWM (peak
resident set of the command's process, read by the child itself at its exit; ffmpeg's encoder
process is not counted). The machine's load average is recorded at the start and end of every run:
the 2 cores are shared. Target: seconds_total (median) <= 180 on the 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench._common import crop_resize, MIN_RUNS, REPO, SHARED, emit, machine, repeat, spread

PRESETS = ("golden-hour", "dusk", "night")


def make_photo(path: Path) -> str:
    src = SHARED / "authors-demo" / "8_3" / "org1.jpg"
    if not src.is_file():
        src = REPO / "src" / "stillwave" / "examples" / "lake.jpg"
    crop_resize(src, (1920, 1080), path)
    return src.parent.name + "/" + src.name if src.parent.name == "8_3" else src.name


#: the command in a child that reports its own peak resident memory (VmHWM) on its last stderr line
_CHILD = (
    "import sys\n"
    "from stillwave.cli import main\n"
    "rc = main(sys.argv[1:])\n"
    "hwm = [ln.split()[1] for ln in open('/proc/self/status') if ln.startswith('VmHWM:')]\n"
    "print('VmHWM_kB', hwm[0] if hwm else -1, file=sys.stderr)\n"
    "sys.exit(rc)\n"
)


def one_run(photo: Path, args, budget: float) -> dict:
    out = photo.parent / "out"
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-c", _CHILD, "timelapse", str(photo), "-o", str(out),
           *sum((["--preset", p] for p in PRESETS), []), "--budget-seconds", str(budget),
           "--size", args.video_size, "--seconds-per-look", "4", "--hold", "1", "--fps", "30"]
    load0 = os.getloadavg()[0]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    total = time.perf_counter() - t
    if r.returncode != 0:
        print(r.stderr[-3000:], file=sys.stderr)
        raise SystemExit(f"timelapse failed with exit code {r.returncode}")
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    hwm = [ln.split()[1] for ln in r.stderr.splitlines() if ln.startswith("VmHWM_kB ")]
    return {"seconds_total": round(total, 2), "stages": summary["stages"],
            "peak_rss_mb": round(int(hwm[-1]) / 1024, 1) if hwm and int(hwm[-1]) > 0 else None,
            "fit_evals": _fit_evals(out), "load_avg_1min": [load0, os.getloadavg()[0]]}


def _fit_evals(out: Path) -> list:
    """Evaluations each look's fit made (scene.json's timelapse.looks[i].fit.evals): a 30-s fit on a
    busy machine makes few, which the timing alone would not show."""
    try:
        meta = json.loads((out / "scene.json").read_text())
        return [lk.get("fit", {}).get("evals") for lk in meta.get("timelapse", {}).get("looks", [])]
    except (OSError, ValueError):
        return []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget-seconds", type=float, default=30.0)
    ap.add_argument("--video-size", default="640x360")
    ap.add_argument("--runs", type=int, default=MIN_RUNS, help=f"timed runs (at least {MIN_RUNS})")
    ap.add_argument("--warmup", type=int, default=1, help="warm-up runs, not counted (default 1)")
    ap.add_argument("--warmup-budget-seconds", type=float, default=5.0,
                    help="fit budget of the warm-up run (default 5: it only fills the caches)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="stillwave-bench-tl-"))
    photo = work / "photo_1920x1080.jpg"
    source = make_photo(photo)
    for _ in range(args.warmup):
        w = one_run(photo, args, args.warmup_budget_seconds)
        print(f"[timelapse] warm-up ({args.warmup_budget_seconds:g}-s fits): {w['seconds_total']:.1f} s",
              file=sys.stderr, flush=True)
    done = []

    def timed_run() -> dict:
        done.append(one_run(photo, args, args.budget_seconds))
        print(f"[timelapse] run {len(done)}: {done[-1]['seconds_total']:.1f} s "
              f"(load {done[-1]['load_avg_1min'][0]:.2f} -> {done[-1]['load_avg_1min'][1]:.2f})",
              file=sys.stderr, flush=True)
        return done[-1]

    runs = repeat(timed_run, args.runs)
    shutil.rmtree(work, ignore_errors=True)
    totals = spread([r["seconds_total"] for r in runs])
    stages = sorted({k for r in runs for k in r["stages"]})
    peaks = [r["peak_rss_mb"] for r in runs if r["peak_rss_mb"] is not None]
    res = {
        "bench": "timelapse",
        "machine": machine(),
        "photo": f"{source} resized to 1920x1080",
        "looks": ["photo", *PRESETS],
        "budget_seconds_per_look": args.budget_seconds,
        "video": f"{args.video_size}, 4 looks x 4 s at 30 fps",
        "runs": len(runs),
        "warmup_runs": args.warmup,
        "warmup_budget_seconds": args.warmup_budget_seconds,
        "seconds_total": round(totals["median"], 2),
        "seconds_total_spread": totals,
        "stage_seconds": {k: round(statistics.median([r["stages"][k] for r in runs if k in r["stages"]]), 2)
                          for k in stages},
        "peak_rss_mb": max(peaks) if peaks else None,
        "each_run": runs,
        "target": "seconds_total (median) <= 180 on 2 cores",
    }
    emit(res, "timelapse")


if __name__ == "__main__":
    main()
