"""Benchmark of the whole pipeline (issue: one command from photo to animation).

    python bench/animate.py      # prints one JSON object as its last line

A 4032x3024 photo (a development photo from ../shared upscaled to that size, or the bundled
example when ../shared is absent) through `stillwave animate` to a 10-second 1920x1080 loop at
30 fps with the default 60 s search; per-stage seconds from the command's own summary.
Target: seconds_total_4032x3024 <= 240 on the 2 cores.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import REPO, SHARED, emit, machine  # noqa: E402


def make_photo(path: Path) -> str:
    from PIL import Image

    src = SHARED / "photos" / "lomiri-Bridge_by_Sander_Klootwijk.jpg"
    if not src.is_file():
        src = REPO / "src" / "stillwave" / "examples" / "lake.jpg"
    im = Image.open(src).convert("RGB")
    w, h = im.size
    # centre-crop to 4:3, then resize to 4032x3024
    if w / h > 4 / 3:
        nw = int(h * 4 / 3)
        im = im.crop(((w - nw) // 2, 0, (w - nw) // 2 + nw, h))
    im.resize((4032, 3024), Image.LANCZOS).save(path, quality=92)
    return src.name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget-seconds", type=float, default=60.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--keep", action="store_true", help="keep the output folder")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="stillwave-bench-"))
    photo = work / "photo_4032x3024.jpg"
    source = make_photo(photo)
    out = work / "out"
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
    res = {
        "bench": "animate",
        "machine": machine(),
        "photo": f"{source} resized to 4032x3024",
        "video": f"1920x1080, {args.seconds:g} s at 30 fps",
        "budget_seconds": args.budget_seconds,
        "seconds_total_4032x3024": round(total, 2),
        "stage_seconds": summary["stages"],
        "energy": summary.get("energy"),
        "water_fraction": summary.get("water_fraction"),
        "target": "seconds_total_4032x3024 <= 240",
    }
    if args.keep:
        res["out"] = str(out)
    else:
        shutil.rmtree(work, ignore_errors=True)
    emit(res, "animate")


if __name__ == "__main__":
    main()
