"""Benchmark of the whole pipeline (issue: one command from photo to animation).

    python -m bench.animate      # prints one JSON object as its last line

A 4032x3024 photo (a development photo from ../shared upscaled to that size, or the bundled
example when ../shared is absent) through `stillwave animate` to a 10-second 1920x1080 loop at
30 fps with the default 60 s search; per-stage seconds from the command's own summary.
Runs --runs times (at least 3, each a fresh folder and process): every figure is the median with
its spread (min, max, all values), seconds_total_4032x3024 the median run's.
Target: seconds_total_4032x3024 <= 240 on the 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench._common import crop_resize, MIN_RUNS, REPO, SHARED, emit, machine, repeat, spread


def make_photo(path: Path) -> str:
    src = SHARED / "photos" / "lomiri-Bridge_by_Sander_Klootwijk.jpg"
    if not src.is_file():
        src = REPO / "src" / "stillwave" / "examples" / "lake.jpg"
    crop_resize(src, (4032, 3024), path)
    return src.name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget-seconds", type=float, default=60.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--keep", action="store_true", help="keep the output folder (the last run's)")
    ap.add_argument("--runs", type=int, default=MIN_RUNS, help=f"runs (at least {MIN_RUNS})")
    args = ap.parse_args()
    n_runs = max(args.runs, MIN_RUNS)
    last = {}

    def one_run() -> dict:
        work = Path(tempfile.mkdtemp(prefix="stillwave-bench-"))
        photo = work / "photo_4032x3024.jpg"
        last["source"] = make_photo(photo)
        out = last["out"] = work / "out"
        load0 = os.getloadavg()[0]
        t = time.perf_counter()
        r = subprocess.run(
            [sys.executable, "-m", "stillwave", "animate", str(photo), "-o", str(out), "--size", "1920x1080",
             "--seconds", str(args.seconds), "--fps", "30", "--budget-seconds", str(args.budget_seconds)],
            capture_output=True, text=True,
        )
        total = time.perf_counter() - t
        if r.returncode != 0:
            print(r.stderr[-3000:], file=sys.stderr)
            raise SystemExit(f"animate failed with exit code {r.returncode}")
        summary = json.loads(r.stdout.strip().splitlines()[-1])
        last["i"] = last.get("i", 0) + 1
        print(f"[animate] run {last['i']}: {total:.1f} s", file=sys.stderr, flush=True)
        if not (args.keep and last["i"] == n_runs):
            shutil.rmtree(work, ignore_errors=True)
        return {"seconds_total": round(total, 2), "stages": summary["stages"], "energy": summary.get("energy"),
                "water_fraction": summary.get("water_fraction"), "load_avg_1min": [load0, os.getloadavg()[0]]}

    runs = repeat(one_run, n_runs)
    source, out = last["source"], last["out"]
    totals = spread([r["seconds_total"] for r in runs])
    stages = sorted({k for r in runs for k in r["stages"]})
    res = {
        "bench": "animate",
        "machine": machine(),
        "photo": f"{source} resized to 4032x3024",
        "video": f"1920x1080, {args.seconds:g} s at 30 fps",
        "budget_seconds": args.budget_seconds,
        "runs": len(runs),
        "seconds_total_4032x3024": round(totals["median"], 2),
        "seconds_total_4032x3024_spread": totals,
        "stage_seconds": {k: round(spread([r["stages"][k] for r in runs if k in r["stages"]])["median"], 2)
                          for k in stages if sum(k in r["stages"] for r in runs) >= MIN_RUNS},
        "stage_seconds_spread": {k: spread([r["stages"][k] for r in runs]) for k in stages
                                 if sum(k in r["stages"] for r in runs) >= MIN_RUNS},
        "energy_spread": spread([r["energy"] for r in runs]) if all(r["energy"] is not None for r in runs) else None,
        "water_fraction": runs[-1]["water_fraction"],
        "each_run": runs,
        "target": "seconds_total_4032x3024 (median) <= 240",
    }
    if args.keep:
        res["out"] = str(out)
    emit(res, "animate")


if __name__ == "__main__":
    main()
