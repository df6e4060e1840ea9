"""Benchmark of `stillwave timelapse` (issue 16): 4 looks of a 1920x1080 photo, 30-s fits each.

    python bench/timelapse.py [--runs 3] [--budget-seconds 30]     # one JSON object as its last line

The photo: a development photo from ../shared (the authors' 8_3 when present: their org1.jpg
resized to 1920x1080, read only, never copied), else the bundled example resized; the looks: the
photo and three presets (golden-hour, dusk, night). Every stage is included and timed by the
command's own summary: scene, segmentation (once), per look the recolouring, the reflection
network and the fit, the median and colour re-solve, the cross-faded video (640x360, 4 s per
look at 30 fps: 480 frames; --video-size) and the viewer. Each run is a fresh process and
folder; a warm-up run (not counted, --warmup 0 to skip) first compiles numba's cache and loads
the weights from disk. Peak memory: the child's maximum resident set (getrusage). The machine's
load average is recorded at the start and end of every run: the 2 cores are shared.
Target: seconds_total (median) <= 180 on the 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import MIN_RUNS, REPO, SHARED, emit, machine, spread  # noqa: E402

PRESETS = ("golden-hour", "dusk", "night")


def make_photo(path: Path) -> str:
    from PIL import Image

    src = SHARED / "authors-demo" / "8_3" / "org1.jpg"
    if not src.is_file():
        src = REPO / "src" / "stillwave" / "examples" / "lake.jpg"
    im = Image.open(src).convert("RGB")
    w, h = im.size
    if w / h > 16 / 9:
        nw = int(h * 16 / 9)
        im = im.crop(((w - nw) // 2, 0, (w - nw) // 2 + nw, h))
    elif w / h < 16 / 9:
        nh = int(w * 9 / 16)
        im = im.crop((0, (h - nh) // 2, w, (h - nh) // 2 + nh))
    im.resize((1920, 1080), Image.LANCZOS).save(path, quality=92)
    return src.parent.name + "/" + src.name if src.parent.name == "8_3" else src.name


def one_run(photo: Path, args) -> dict:
    out = photo.parent / "out"
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-m", "stillwave", "timelapse", str(photo), "-o", str(out),
           *sum((["--preset", p] for p in PRESETS), []), "--budget-seconds", str(args.budget_seconds),
           "--size", args.video_size, "--seconds-per-look", "4", "--hold", "1", "--fps", "30"]
    load0 = os.getloadavg()[0]
    t = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    r = subprocess.run(cmd, capture_output=True, text=True)
    total = time.perf_counter() - t
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if r.returncode != 0:
        print(r.stderr[-3000:], file=sys.stderr)
        raise SystemExit(f"timelapse failed with exit code {r.returncode}")
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    return {"seconds_total": round(total, 2), "stages": summary["stages"],
            # ru_maxrss of the children is the largest of any child so far (never lower than before)
            "peak_rss_mb": round(peak_kb / 1024, 1), "peak_rss_mb_before": round(before / 1024, 1),
            "load_avg_1min": [load0, os.getloadavg()[0]]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget-seconds", type=float, default=30.0)
    ap.add_argument("--video-size", default="640x360")
    ap.add_argument("--runs", type=int, default=MIN_RUNS)
    ap.add_argument("--warmup", type=int, default=1)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="stillwave-bench-tl-"))
    photo = work / "photo_1920x1080.jpg"
    source = make_photo(photo)
    for i in range(args.warmup):
        w = one_run(photo, args)
        print(f"[timelapse] warm-up: {w['seconds_total']:.1f} s", file=sys.stderr, flush=True)
    runs = []
    for i in range(args.runs):
        runs.append(one_run(photo, args))
        print(f"[timelapse] run {i + 1}: {runs[-1]['seconds_total']:.1f} s", file=sys.stderr, flush=True)
    shutil.rmtree(work, ignore_errors=True)
    totals = [r["seconds_total"] for r in runs]
    stages = sorted({k for r in runs for k in r["stages"]})
    enough = len(runs) >= MIN_RUNS
    res = {
        "bench": "timelapse",
        "machine": machine(),
        "photo": f"{source} resized to 1920x1080",
        "looks": ["photo", *PRESETS],
        "budget_seconds_per_look": args.budget_seconds,
        "video": f"{args.video_size}, 4 looks x 4 s at 30 fps",
        "runs": len(runs),
        "warmup_runs": args.warmup,
        "seconds_total": round(statistics.median(totals), 2),
        "seconds_total_spread": spread(totals) if enough else {"values": totals, "note": f"fewer than {MIN_RUNS} runs: no spread"},
        "stage_seconds": {k: round(statistics.median([r["stages"][k] for r in runs if k in r["stages"]]), 2) for k in stages},
        "peak_rss_mb": max(r["peak_rss_mb"] for r in runs),
        "each_run": runs,
        "target": "seconds_total (median) <= 180 on 2 cores",
    }
    emit(res, "timelapse")


if __name__ == "__main__":
    main()
