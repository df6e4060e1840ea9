"""Benchmark of the water segmentation. The last line printed is one JSON object.

    python -m bench.segment [--n-synthetic 40] [--runs 3] [--skip-timing] [--backend-ratio]

- iou_synthetic: mean IoU (masks.is_water vs label) of the full pipeline on held-out synthetic
  composites: rendered by stillwave.render under sky/shore photos that no training
  composite used (the training script's held-out split, same seeds); where the sky photo
  shows water of its own (original model, P >= 0.1) the pixels are ignored, as in training.
- iou_photos_mean / iou_photos_min (iou_photos: the mean, under its older name): IoU on
  every water photo of ../shared/photos against hand-drawn polygons (bench/segment_masks.json:
  water, not_water, and ignored regions and bands where the truth cannot be drawn; the photos
  stay in ../shared). Four of them (data.EVAL_PHOTOS) were never trained on; the others were
  training photos (pseudo-labels where the original model was sure, composite backgrounds).
- iou_authors_mean / iou_authors_min: IoU against the paper authors' own masks of the five
  scenes in ../shared/authors-demo (evaluation only; skipped, saying why, when it is absent).
- the same numbers for the original ADE20K model (water + sea), where ../shared has it.
- --max-edge PX: the framework's finest level (default SegmentSettings', 2048).
- seconds_4032x3024 / peak_rss_mb_4032x3024: one 4032x3024 photo through the whole
  pipeline in a fresh process (model loaded, exported to ONNX and warmed up first, timed
  apart as warmup_seconds_4032x3024; the median of --runs runs (at least 3), with the spread;
  the peak RSS is that process's maximum resident set, model and photo included).
- backend_cpu_ratio (--backend-ratio): CPU seconds per 512x512 patch of eager PyTorch
  (channels_last) over ONNX Runtime's, each the median of 3 runs in one fresh process.
- importer_agreement: share of pixels where the rebuilt ADE20K network's class map equals
  the TFLite runtime's, over the development photos (needs ai-edge-litert).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bench._common import MIN_RUNS, REPO, SHARED, emit, machine, peak_rss_mb, repeat, spread
from stillwave.masks import is_water

TFLITE = SHARED / "models" / "deeplabv3_mnv2_ade20k_uint8.tflite"
PHOTOS = SHARED / "photos"
AUTHORS = SHARED / "authors-demo"


def iou(pred: np.ndarray, gt: np.ndarray) -> float:
    """IoU of the mask's water (stillwave.masks.is_water) against the label (1 water, 0 not; 255 = ignored)."""
    from stillwave.masks import is_water

    valid = gt != 255
    p, g = is_water(pred) & valid, (gt == 1) & valid
    u = (p | g).sum()
    return float((p & g).sum() / u) if u else 1.0


def heldout_composites(n: int, held_names: list[str] | None):
    """The training script's held-out composites: same sky/shore photos (recorded with the
    weights: photos held out of training in which the original model sees no water), same seeds."""
    from stillwave_train.segment.data import load_small, make_composite, registry_photos, shared_photos

    pool = shared_photos(PHOTOS) + registry_photos()
    if held_names is None:
        held = pool[::7]
    else:
        by_name = {str(p): p for p in pool}
        by_name.update({str(p.resolve()): p for p in pool})
        held = [by_name.get(h) or Path(h) for h in held_names]
        held = [p for p in held if p.is_file()]
    if not held:
        return
    from stillwave_train.segment.train import teacher_maps

    if not TFLITE.is_file():
        return
    water = teacher_maps(Path(os.environ.get("STILLWAVE_SEGMENT_CACHE", "/tmp/stillwave-segment-bench")), TFLITE, held,
                         arch="deeplab")
    skies = [load_small(p, 768) for p in held]
    for i in range(n):
        rng = np.random.default_rng([1000, i])  # train.py: seed + 1000 for the held-out split
        k = int(rng.integers(len(skies)))
        obj = skies[int(rng.integers(len(skies)))]
        # The sky photo's own water (original model) is ignored, as in training.
        yield make_composite(skies[k], rng, 384, objects=obj, sky_water=water[str(held[k])])


def hand_mask(r: dict, shape: tuple[int, int]) -> np.ndarray:
    """One photo's label from its polygons (bench/segment_masks.json): 1 inside the 'water'
    polygons, 0 inside 'not_water' ones, 255 (not scored) inside 'ignore' ones and within
    width/2 of each 'ignore_lines' polyline ([width, [[x, y], ...]])."""
    import cv2

    m = np.zeros(shape, np.uint8)
    for poly in r["water"]:
        cv2.fillPoly(m, [np.array(poly, np.int32)], 1)
    for poly in r["not_water"]:
        cv2.fillPoly(m, [np.array(poly, np.int32)], 0)
    for poly in r.get("ignore", []):
        cv2.fillPoly(m, [np.array(poly, np.int32)], 255)
    for width, line in r.get("ignore_lines", []):
        cv2.polylines(m, [np.array(line, np.int32)], False, 255, int(width))
    return m


def hand_masks():
    from stillwave.io import load_photo

    spec = json.loads((REPO / "bench" / "segment_masks.json").read_text())
    for name, r in spec["photos"].items():
        f = PHOTOS / name
        if not f.is_file():
            continue
        photo = load_photo(f)
        if [photo.shape[1], photo.shape[0]] != r["size"]:
            raise SystemExit(f"{name} is {photo.shape[1]}x{photo.shape[0]}, its polygons were drawn on {r['size']}")
        yield name, photo, hand_mask(r, photo.shape[:2])


def authors_masks():
    """The paper authors' own masks of the five scenes in ../shared/authors-demo (their public
    demo: for evaluation only, read from there, never copied). -> (scene, photo, label)."""
    import cv2

    from stillwave.io import load_photo

    for d in sorted(p for p in AUTHORS.iterdir() if p.is_dir()):
        f, mf = d / "org1.jpg", d / "msk.png"
        if not (f.is_file() and mf.is_file()):
            continue
        photo = load_photo(f)  # EXIF orientation applied, as the authors' mask is
        m = cv2.imread(str(mf), cv2.IMREAD_GRAYSCALE)
        if m.shape != photo.shape[:2]:
            m = cv2.resize(m, (photo.shape[1], photo.shape[0]), interpolation=cv2.INTER_NEAREST)
        yield d.name, photo, is_water(m).astype(np.uint8)


def score(net, comps, photos, authors=(), settings=None) -> dict:
    from stillwave.segment.infer import NetPredictor, water_probability
    from stillwave.segment.settings import SegmentSettings

    st = settings or SegmentSettings()
    pred = NetPredictor(net)
    syn = [iou(water_probability(img, pred, settings=st).mask, lab) for img, lab in comps]
    ph = {name: iou(water_probability(photo, pred, settings=st).mask, m) for name, photo, m in photos}
    au = {name: iou(water_probability(photo, pred, settings=st).mask, m) for name, photo, m in authors}
    return {"synthetic": syn, "photos": ph, "authors": au}


def _mean_min(d: dict) -> tuple[float | None, float | None]:
    v = list(d.values())
    return (float(np.mean(v)), float(np.min(v))) if v else (None, None)


def importer_agreement() -> dict | None:
    try:
        import ai_edge_litert.interpreter  # noqa: F401
    except ImportError:
        return None
    from stillwave.io import load_photo
    from stillwave_train.segment.tflite_import import RuntimeComparison, build_ade20k

    cmp = RuntimeComparison(build_ade20k(TFLITE), TFLITE)
    per = {}
    for p in sorted(PHOTOS.iterdir()):
        if p.suffix.lower() not in (".jpg", ".png"):
            continue
        _, ours, ref = cmp.compare(load_photo(p))
        per[p.name] = float((ours == ref).mean())
    return {"mean": float(np.mean(list(per.values()))), "min": float(min(per.values())), "per_photo": per}


def _timing_child(photo_path: str, runs: int, weights: str | None = None) -> None:
    import cv2

    from stillwave.io import load_photo
    from stillwave.segment.build import build_water
    from stillwave.segment.infer import NetPredictor, water_probability

    if photo_path:
        photo = cv2.resize(load_photo(photo_path), (4032, 3024), interpolation=cv2.INTER_CUBIC)
    else:  # a synthetic stand-in: sky over a dark lake
        photo = np.zeros((3024, 4032, 3), np.uint8)
        photo[:1400] = (170, 190, 220)
        photo[1400:] = (30, 60, 90)
    t, c = time.perf_counter(), time.process_time()
    pred = NetPredictor(build_water(weights))
    pred(np.zeros((1, 512, 512, 3), np.uint8))  # warm-up: load, export to ONNX, make the sessions
    warm = (time.perf_counter() - t, time.process_time() - c)

    def once() -> tuple[float, float, int]:
        t, c = time.perf_counter(), time.process_time()
        r = water_probability(photo, pred)
        return time.perf_counter() - t, time.process_time() - c, r.patches

    timed_runs = repeat(once, runs)
    secs, cpu, patches = [r[0] for r in timed_runs], [r[1] for r in timed_runs], timed_runs[-1][2]
    print(json.dumps({"seconds": secs, "cpu_seconds": cpu, "patches": patches, "loadavg": os.getloadavg()[0],
                      "backend": pred.backend, "threads": pred.threads, "warmup_seconds": warm[0], "warmup_cpu_seconds": warm[1],
                      "peak_rss_mb": peak_rss_mb()}))


def _backend_child(runs: int, weights: str | None = None) -> None:
    from stillwave.segment.build import build_water
    from stillwave.segment.infer import NetPredictor

    rng = np.random.default_rng(0)
    batch = rng.integers(0, 255, (4, 512, 512, 3), dtype=np.uint8)
    out = {}
    for backend in ("torch", "onnxruntime"):
        pred = NetPredictor(build_water(weights), backend=backend)
        pred(batch[:1])  # warm-up (export, sessions)
        cpu, wall = [], []
        for _ in range(max(runs, MIN_RUNS)):
            t, c = time.perf_counter(), time.process_time()
            pred(batch)
            wall.append((time.perf_counter() - t) / len(batch))
            cpu.append((time.process_time() - c) / len(batch))
        out[backend] = {"cpu_s_per_patch": spread(cpu), "wall_s_per_patch": spread(wall), "threads": pred.threads}
    out["cpu_ratio_torch_over_onnxruntime"] = out["torch"]["cpu_s_per_patch"]["median"] / out["onnxruntime"]["cpu_s_per_patch"]["median"]
    out["loadavg"] = os.getloadavg()[0]
    print(json.dumps(out))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-synthetic", type=int, default=40)
    ap.add_argument("--runs", type=int, default=MIN_RUNS)
    ap.add_argument("--backend-ratio", action="store_true", help="only time the torch and onnxruntime backends per patch")
    ap.add_argument("--skip-timing", action="store_true")
    ap.add_argument("--skip-baseline", action="store_true")
    ap.add_argument("--max-edge", type=int, default=None,
                    help="the framework's finest level (default: SegmentSettings' default, 2048)")
    ap.add_argument("--weights", default=None,
                    help="score this safetensors file (a MosaicWaterNet) instead of the shipped weights")
    ap.add_argument("--skip-photos", action="store_true", help="leave out the real photos and the authors' scenes")
    ap.add_argument("--_time", dest="time_photo", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.time_photo is not None:
        _timing_child(a.time_photo, a.runs, a.weights)
        return 0
    if a.backend_ratio:
        _backend_child(a.runs, a.weights)
        return 0

    import torch

    from stillwave.segment.build import WATER_RECORD, build_water
    from stillwave_train.segment.tflite_import import build_water_from_tflite

    t0 = time.time()
    rec = json.loads(WATER_RECORD.read_text()) if WATER_RECORD.is_file() else {}
    if a.weights:
        from stillwave.provenance import sha256_file

        side = Path(a.weights).with_suffix(".json")
        rec = {**rec, **(json.loads(side.read_text()) if side.is_file() else {}), "sha256": sha256_file(a.weights)}
    comps = list(heldout_composites(a.n_synthetic, rec.get("heldout_sky_photos")))
    photos = [] if a.skip_photos else list(hand_masks())
    authors = list(authors_masks()) if AUTHORS.is_dir() and not a.skip_photos else []
    from stillwave.segment.settings import SegmentSettings

    st = SegmentSettings(max_edge=a.max_edge) if a.max_edge else SegmentSettings()
    res: dict = {"machine": {**machine(), "torch": torch.__version__, "loadavg_start": os.getloadavg()[0]}}
    res["weights"] = {"file": a.weights or "shipped", "sha256": rec.get("sha256"), "steps": rec.get("steps"),
                      "git_commit": rec.get("git_commit"), "architecture": rec.get("architecture")}
    res["max_edge"] = st.max_edge
    ours = score(build_water(a.weights), comps, photos, authors, st)
    res["iou_synthetic"] = float(np.mean(ours["synthetic"])) if comps else None
    res["iou_synthetic_min"] = float(np.min(ours["synthetic"])) if comps else None
    res["iou_photos_mean"], res["iou_photos_min"] = _mean_min(ours["photos"])
    res["iou_photos"] = res["iou_photos_mean"]  # its older name
    res["iou_photos_each"] = ours["photos"]
    res["photo_masks"] = "hand-drawn polygons, bench/segment_masks.json"
    if authors:
        res["iou_authors_mean"], res["iou_authors_min"] = _mean_min(ours["authors"])
        res["iou_authors_each"] = ours["authors"]
        res["authors_masks"] = "the paper authors' own masks, ../shared/authors-demo (evaluation only)"
    else:
        res["iou_authors_mean"] = res["iou_authors_min"] = None
        res["iou_authors_skipped"] = ("--skip-photos" if a.skip_photos else
                                      f"{AUTHORS.resolve()} is not here (the development share only): no authors' masks")
    res["n_synthetic"] = len(comps)
    if TFLITE.is_file() and not a.skip_baseline:
        base = score(build_water_from_tflite(TFLITE), comps, photos, authors, st)
        res["ade20k_iou_synthetic"] = float(np.mean(base["synthetic"])) if comps else None
        res["ade20k_iou_photos"] = float(np.mean(list(base["photos"].values()))) if base["photos"] else None
        res["ade20k_iou_photos_each"] = base["photos"]
        if authors:
            res["ade20k_iou_authors_mean"], res["ade20k_iou_authors_min"] = _mean_min(base["authors"])
            res["ade20k_iou_authors_each"] = base["authors"]
        agree = importer_agreement()
        if agree:
            res["importer_agreement"] = agree["mean"]
            res["importer_agreement_min"] = agree["min"]
    if not a.skip_timing:
        big = PHOTOS / "lomiri-Bridge_by_Sander_Klootwijk.jpg"
        out = subprocess.run([sys.executable, "-m", "bench.segment", "--_time", str(big) if big.is_file() else "", "--runs", str(a.runs),
                              *(["--weights", a.weights] if a.weights else [])],
                             capture_output=True, text=True)
        if out.returncode != 0:
            print(out.stderr[-3000:], file=sys.stderr)
        else:
            t = json.loads(out.stdout.strip().splitlines()[-1])
            res["seconds_4032x3024"] = float(np.median(t["seconds"]))
            res["seconds_4032x3024_runs"] = t["seconds"]
            res["seconds_4032x3024_spread"] = spread(t["seconds"])
            res["cpu_seconds_4032x3024_runs"] = t["cpu_seconds"]  # both threads together
            res["loadavg_during_timing"] = t["loadavg"]
            res["backend_4032x3024"] = f"{t['backend']}, {t['threads']} threads"
            res["warmup_seconds_4032x3024"] = t["warmup_seconds"]  # model load + export, before the timed runs
            res["warmup_cpu_seconds_4032x3024"] = t["warmup_cpu_seconds"]
            res["patches_4032x3024"] = t["patches"]
            res["peak_rss_mb_4032x3024"] = t["peak_rss_mb"]
            res["timing_photo"] = big.name if big.is_file() else "synthetic stand-in"
    res["machine"]["loadavg_end"] = os.getloadavg()[0]
    res["bench_seconds"] = time.time() - t0
    emit(res, "segment")
    return 0


if __name__ == "__main__":
    sys.exit(main())
