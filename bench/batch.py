"""Benchmark of `stillwave batch`: throughput of 8 photos on 1 and 2 local workers, and on Ray.

    python -m bench.batch [--runs 3] [--modes 1,2,ray] [--size 480x300]   # JSON last line
    python -m bench.batch --real 3 [--real-size 1920x1200]                 # the cost at real settings

Eight photos (the development photos of ../shared/photos, else the bundled example under eight
names), each resized to --size, through `stillwave batch` as a subprocess with small fits
(--max-evals 12, a 2-s 320x200 loop at 10 fps, no viewer: seconds a photo, so that the bench
fits a shared 2-core machine; docs/BATCH.md scales the figures to real settings). A warm-up
batch of one photo (numba's cache, the first ONNX export) is not counted. Each mode runs --runs
times in a fresh folder: every figure is the median with its spread.

Reported per mode: wall seconds, photos per hour, CPU-seconds per photo (user + system of the
batch and its workers: RUSAGE_CHILDREN, local modes only: Ray's workers belong to its raylet)
and the peak resident memory of the largest process (the batch or one worker);
scaling_efficiency = (photos per hour with 2 workers / with 1) / 2.

--real N instead batches N photos (--real-size) once with `animate`'s defaults (a 60-s fit, an
8-s loop at 30 fps at the photo's size, the viewer) on one worker of all the cores: the cost of a
real photo (the median of the N photos' seconds, CPU-seconds per photo, peak memory), the figures
docs/BATCH.md scales to a 10,000-photo job.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench._common import MIN_RUNS, REPO, SHARED, crop_resize, emit, machine, spread

SMALL = ["--max-evals", "12", "--budget-seconds", "120", "--size", "320x200", "--seconds", "2", "--fps", "10",
         "--no-viewer"]
N_PHOTOS = 8


def make_photos(folder: Path, size: tuple[int, int]) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    srcs = sorted(p for p in (SHARED / "photos").glob("*") if p.suffix.lower() in (".jpg", ".png"))
    srcs = [p for p in srcs if "kodak" not in p.name][:N_PHOTOS] if len(srcs) >= N_PHOTOS else []
    if not srcs:
        srcs = [REPO / "src" / "stillwave" / "examples" / "lake.jpg"] * N_PHOTOS
    for i, src in enumerate(srcs):
        crop_resize(src, size, folder / f"{i:02d}_{src.stem[:40]}.jpg")
    return [s.name for s in srcs]


def run_batch(photos: Path, out: Path, extra: list[str], options: list[str] = SMALL) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load0 = os.getloadavg()[0]
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "stillwave", "batch", str(photos), "-o", str(out), *options, *extra],
                       capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        print(r.stderr[-3000:], file=sys.stderr)
        raise SystemExit(f"stillwave batch {' '.join(extra)} failed with exit code {r.returncode}")
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    records = json.loads((out / "batch.json").read_text())["photos"]
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "peak_rss_mb": round(after.ru_maxrss / 1024, 1),
            "done": summary["done"], "workers": summary["workers"], "threads": summary["threads"],
            "photo_seconds_median": sorted(r["seconds"] for r in records)[len(records) // 2],
            "photo_seconds": [r["seconds"] for r in records],
            "stage_seconds": [r["stages"] for r in records],
            "load_avg_1min": [load0, os.getloadavg()[0]]}


MODES = {"1": ["--workers", "1"], "2": ["--workers", "2"], "ray": ["--ray", "--threads", "1"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=MIN_RUNS, help=f"runs of each mode (at least {MIN_RUNS})")
    ap.add_argument("--modes", default="1,2,ray", help="comma-separated: 1, 2 (local workers), ray")
    ap.add_argument("--size", default="480x300", help="the photos' size (WxH)")
    ap.add_argument("--real", type=int, default=0, metavar="N", help="batch N photos at animate's defaults instead")
    ap.add_argument("--real-size", default="1920x1200", help="their size (WxH)")
    args = ap.parse_args()
    if args.real:
        return real(args)
    runs = max(args.runs, MIN_RUNS)
    modes = [m for m in args.modes.split(",") if m]
    if "ray" in modes:
        try:
            import ray  # noqa: F401
        except ImportError:
            print('[batch] Ray is not installed (pip install "stillwave[ray]"): skipping --ray', file=sys.stderr)
            modes.remove("ray")
    size = tuple(int(v) for v in args.size.split("x"))
    work = Path(tempfile.mkdtemp(prefix="stillwave-bench-batch-"))
    try:
        photos = work / "photos"
        sources = make_photos(photos, size)
        warm = work / "warm"
        warm.mkdir()
        shutil.copy(next(photos.iterdir()), warm / "warm.jpg")
        run_batch(warm, work / "warm_out", MODES["1"])
        each: dict[str, list[dict]] = {m: [] for m in modes}
        for i in range(runs):  # the modes interleaved: a change of the machine's load hits them all
            for m in modes:
                out = work / f"out_{m}_{i}"
                rec = run_batch(photos, out, MODES[m])
                if rec["done"] != N_PHOTOS:
                    raise SystemExit(f"mode {m}: {rec['done']} of {N_PHOTOS} photos done")
                each[m].append(rec)
                print(f"[batch] run {i + 1} mode {m}: {rec['wall_s']:.1f} s, {rec['cpu_s']:.0f} CPU-s",
                      file=sys.stderr, flush=True)
                shutil.rmtree(out, ignore_errors=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    res: dict = {"bench": "batch", "machine": machine(), "photos": N_PHOTOS, "photo_size": args.size,
                 "sources": sources, "animate_options": " ".join(SMALL), "runs": runs, "modes": {}}
    for m, recs in each.items():
        wall = spread([r["wall_s"] for r in recs])
        row = {"workers": recs[0]["workers"], "threads": recs[0]["threads"], "wall_s": round(wall["median"], 2),
               "wall_s_spread": wall, "photos_per_hour": round(N_PHOTOS * 3600 / wall["median"], 1),
               "photo_seconds_median": spread([r["photo_seconds_median"] for r in recs])["median"],
               "peak_rss_mb": max(r["peak_rss_mb"] for r in recs), "each_run": recs}
        if m != "ray":
            cpu = spread([r["cpu_s"] / N_PHOTOS for r in recs])
            row.update(cpu_s_per_photo=round(cpu["median"], 2), cpu_s_per_photo_spread=cpu)
        res["modes"][m] = row
    if "1" in res["modes"] and "2" in res["modes"]:
        res["scaling_efficiency_2_workers"] = round(
            res["modes"]["2"]["photos_per_hour"] / res["modes"]["1"]["photos_per_hour"] / 2, 3)
    if "ray" in res["modes"] and "1" in res["modes"]:
        res["ray_vs_1_worker"] = round(res["modes"]["ray"]["photos_per_hour"] / res["modes"]["1"]["photos_per_hour"], 3)
    emit(res, "batch")


def real(args) -> None:
    n = max(args.real, MIN_RUNS)
    size = tuple(int(v) for v in args.real_size.split("x"))
    work = Path(tempfile.mkdtemp(prefix="stillwave-bench-batch-"))
    try:
        photos = work / "photos"
        sources = make_photos(photos, size)[:n]
        for extra in sorted(photos.iterdir())[n:]:
            extra.unlink()
        rec = run_batch(photos, work / "out", ["--workers", "1"], options=[])
        scenes = [d for d in (work / "out").iterdir() if d.is_dir() and not d.name.startswith("_")]
        scene_mb = [sum(f.stat().st_size for f in d.rglob("*") if f.is_file()) / 1e6 for d in scenes]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    secs = spread(rec["photo_seconds"])
    stages = sorted({k for st in rec["stage_seconds"] for k in st})
    emit({"bench": "batch_real", "machine": machine(), "photos": n, "photo_size": args.real_size, "sources": sources,
          "animate_options": "the defaults (60-s fit, 8-s loop at 30 fps at the photo's size, viewer)",
          "workers": rec["workers"], "threads": rec["threads"], "wall_s": rec["wall_s"],
          "photo_seconds_median": round(secs["median"], 2), "photo_seconds_spread": secs,
          "stage_seconds_median": {k: round(spread([st.get(k, 0.0) for st in rec["stage_seconds"]])["median"], 2)
                                   for k in stages},
          "cpu_s_per_photo": round(rec["cpu_s"] / n, 1), "peak_rss_mb": rec["peak_rss_mb"],
          "scene_folder_mb": round(spread(scene_mb)["median"], 1), "scene_folder_mb_spread": spread(scene_mb),
          "photos_per_hour": round(n * 3600 / rec["wall_s"], 1), "each": rec}, "batch_real")


if __name__ == "__main__":
    main()
