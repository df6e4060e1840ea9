"""Benchmark of the reflection texture: quality on the held-out synthetic set and the
time and memory of a whole 4032×3024 photo.

    python -m bench.reflect [--data data/reflect] [--weights W] [--repeat 3] [--8k]

Quality: mean L1 on water pixels (values in [0, 1]) over the held-out pairs (split by source
image), each with a fixed random mask (seed 1234), for the network, for the input patch itself
taken as the texture (identity), and for the input blurred with the Gaussian that scores best
(blur). Also what predicting at half and quarter resolution costs (the whole-photo path works
at a reduced resolution). When DATA has no held-out shards, a held-out set is rendered first
(seeded, into a temporary folder).

Authors' scenes: on ../shared/authors-demo (skipped, saying why, when absent), with
the authors' mask given, our texture against theirs: l1_gain, l1_gain_photo and clipped per
scene (``authors_scenes``) and their means (``authors_l1_gain``, ``authors_l1_gain_photo``,
``authors_clipped``); see :func:`authors`.

Speed: a child process per size (OMP_WAIT_POLICY=PASSIVE unless set) runs predict_reflection
with the default settings on a 4032×3024 photo with ~44% water (a warm-up on a small photo
first), reporting the median and spread of --repeat runs (at least 3) and its peak resident memory (VmHWM). Prints one JSON object as its last line.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._common import MIN_RUNS, REPO, SHARED, emit, machine, peak_rss_mb, repeat, spread

BLUR_SIGMAS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)


def _heldout(data: Path | None) -> tuple[np.ndarray, np.ndarray, str]:
    from stillwave_train.reflect.dataset import generate, list_shards, load_shard

    if data is not None and list_shards(data, "heldout"):
        root, where = data, str(data)
    else:
        root = Path(tempfile.mkdtemp(prefix="stillwave-reflect-heldout-"))
        generate(root, split="heldout", n_shards=4, shard_size=32, seed=0, log=None)
        where = f"rendered now into {root} (seed 0)"
    xs, ys = [], []
    for p in list_shards(root, "heldout"):
        x, y, _ = load_shard(p)
        xs.append(x)
        ys.append(y)
    return np.concatenate(xs), np.concatenate(ys), where


def _predict(net, x8: np.ndarray, m: np.ndarray, factor: int = 1, batch: int = 16) -> np.ndarray:
    """(N, 224, 224, 3) float predictions in [0, 1] (train.predict_pairs: the network's own
    formulation, plain or colour-normalised); with factor > 1 the input and mask are downscaled
    by it, predicted, and the prediction upsampled back (bilinear)."""
    import cv2

    from stillwave_train.reflect.train import predict_pairs

    if factor > 1:
        s = 224 // factor
        x8 = np.stack([cv2.resize(t, (s, s), interpolation=cv2.INTER_AREA) for t in x8])
        m = np.stack([cv2.resize(t, (s, s), interpolation=cv2.INTER_AREA) for t in m])
    y = np.clip(predict_pairs(net, x8, m, batch), 0, 1)
    if factor > 1:
        y = np.stack([cv2.resize(t, (224, 224), interpolation=cv2.INTER_LINEAR) for t in y])
    return y


def quality(args) -> dict:
    import cv2
    import torch

    from stillwave.reflect.build import load_net
    from stillwave_train.reflect.train import heldout_masks, l1_gain, predict_pairs, water_l1

    torch.set_num_threads(args.threads or torch.get_num_threads())
    x8, y8, where = _heldout(args.data)
    m = heldout_masks(len(x8))
    y = y8.astype(np.float32) / 255.0
    x = x8.astype(np.float32) / 255.0
    net = load_net(args.weights)
    res = {"heldout_pairs": int(len(x8)), "heldout_source": where}
    p_full = _predict(net, x8, m)
    res["l1_heldout"] = water_l1(p_full, y, m)
    res["l1_identity"] = water_l1(x, y, m)
    # realism_judge's l1_gain (best per-channel gain: colour and brightness are the fit's)
    raw = np.clip(predict_pairs(net, x8, m), 0, None)
    res["l1_gain_heldout"] = l1_gain(raw, y, m)
    res["l1_gain_identity"] = l1_gain(x, y, m)
    st = _settings(args.photo_share, args.photo_blur, args.dim_channel)
    if st.photo_share > 0 or st.dim_channel > 0:
        # the same texture with the photo's share mixed in and dim channels revived as
        # predict_reflection does (the pairs' patches taken as 224 px of a 4:3 photo at the
        # 1024-px work size: 768 lines)
        from stillwave.reflect.infer import after_stitch

        mixed = np.stack([after_stitch(t, xx, mm.astype(np.float32), mm >= 0.5, st, blur=st.photo_blur * 768 / 224)
                          for t, xx, mm in zip(raw, x8, m)])
        res["l1_gain_heldout_mixed"] = l1_gain(mixed, y, m)
    blur = {s: water_l1(np.stack([cv2.GaussianBlur(t, (0, 0), s) for t in x]), y, m) for s in BLUR_SIGMAS}
    best = min(blur, key=blur.get)
    res["l1_blur"], res["blur_sigma_px"] = blur[best], best
    # A stronger reference: the best blur times the one global gain
    # (fitted on this very set) that scores best, i.e. undoing the water's average darkening.
    xb = np.stack([cv2.GaussianBlur(t, (0, 0), best) for t in x])
    gains = {g: water_l1(np.clip(xb * g, 0, 1), y, m) for g in np.round(np.arange(1.0, 6.01, 0.25), 2)}
    g = min(gains, key=gains.get)
    res["l1_blur_gain"], res["blur_gain"] = gains[g], float(g)
    # What a reduced working resolution costs: predict at 1/2 and 1/4 of the patch's resolution.
    p_half, p_quarter = _predict(net, x8, m, 2), _predict(net, x8, m, 4)
    res["l1_heldout_half_res"] = water_l1(p_half, y, m)
    res["l1_heldout_quarter_res"] = water_l1(p_quarter, y, m)
    # The plain L1 is dominated by colour, which the water hides (a per-channel gain); the
    # same L1 after each patch's best per-channel affine colour map measures structure, i.e.
    # what a reduced resolution actually loses.
    for name, p in (("heldout", p_full), ("heldout_half_res", p_half), ("heldout_quarter_res", p_quarter), ("identity", x)):
        res[f"l1_affine_{name}"] = water_l1(np.stack([_affine_fit(a, b, mm >= 0.5) for a, b, mm in zip(p, y, m)]), y, m)
    down_up = lambda f: np.stack([cv2.resize(cv2.resize(t, (224 // f, 224 // f), interpolation=cv2.INTER_AREA), (224, 224)) for t in y])  # noqa: E731
    res["l1_target_down_up_half"] = water_l1(down_up(2), y, m)
    res["l1_target_down_up_quarter"] = water_l1(down_up(4), y, m)
    return {k: (round(v, 5) if isinstance(v, float) else v) for k, v in res.items()}


AUTHORS = SHARED / "authors-demo"
JUDGE = SHARED / "tools" / "realism_judge.py"


def _settings(photo_share: float | None = None, photo_blur: float | None = None, dim_channel: float | None = None):
    from stillwave.reflect.settings import ReflectSettings

    kw = {k: v for k, v in (("photo_share", photo_share), ("photo_blur", photo_blur), ("dim_channel", dim_channel))
          if v is not None}
    return ReflectSettings(**kw)


def authors(weights: str | None, look: Path | None = None, photo_share: float | None = None,
            photo_blur: float | None = None, dim_channel: float | None = None) -> dict:
    """On the paper authors' own scenes (../shared/authors-demo: their photo, mask and
    texture), our texture from their photo and mask against their texture with
    ../shared/tools/realism_judge.py's texture mode: l1_gain (best per-channel gain), the same
    for the photo itself (l1_gain_photo, the baseline to beat), and the fraction of water
    pixels with a channel at 254 or more (clipped; also the authors' texture's own). The files
    are read where they are, never copied; the target is l1_gain <= 0.8 l1_gain_photo and
    clipped <= the authors' + 1 percentage point on every scene. With ``look`` (a folder, e.g.
    under the git-ignored bench/results/) each scene's photo | authors' texture | ours is written
    there side by side (``authors_<scene>.jpg``, 480 px per panel), to be looked at, never committed."""
    if not AUTHORS.is_dir():
        return {"authors_skipped": f"{AUTHORS} is absent (the authors' demo scenes are not shipped with stillwave)"}
    if not JUDGE.is_file():
        return {"authors_skipped": f"{JUDGE} is absent"}
    import importlib.util

    from PIL import Image, ImageOps

    from stillwave.io import load_photo
    from stillwave.reflect.build import load_net
    from stillwave.reflect.infer import predict_reflection

    settings = _settings(photo_share, photo_blur, dim_channel)
    spec = importlib.util.spec_from_file_location("realism_judge", JUDGE)
    judge = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(judge)
    net = load_net(weights)
    per: dict = {}
    with tempfile.TemporaryDirectory(prefix="stillwave-authors-") as tmp:
        for d in sorted(p for p in AUTHORS.iterdir() if (p / "org1.jpg").is_file() and (p / "msk.png").is_file() and (p / "tex1.jpg").is_file()):
            import cv2

            photo = load_photo(d / "org1.jpg")
            mask = np.asarray(ImageOps.exif_transpose(Image.open(d / "msk.png")).convert("L"))
            if mask.shape != photo.shape[:2]:
                mask = cv2.resize(mask, (photo.shape[1], photo.shape[0]), interpolation=cv2.INTER_LINEAR)
            t0 = time.perf_counter()
            tex = predict_reflection(photo, np.ascontiguousarray(mask), net, settings)
            dt = time.perf_counter() - t0
            out = Path(tmp) / f"{d.name}.png"
            Image.fromarray(tex).save(out)
            sc = judge.texture_scores(str(d / "org1.jpg"), str(out), str(d / "msk.png"), str(d / "tex1.jpg"))
            ref = judge.load(str(d / "tex1.jpg"))
            w = judge.load(str(d / "msk.png"), (ref.shape[1], ref.shape[0]), "L") > 0.5
            sc["clipped_authors"] = float((ref[w] >= 254 / 255).any(1).mean())
            sc = {k: round(float(v), 4) for k, v in sc.items()}
            sc["target_met"] = bool(sc["l1_gain"] <= 0.8 * sc["l1_gain_photo"] and sc["clipped"] <= sc["clipped_authors"] + 0.01)
            sc["seconds"] = round(dt, 1)
            per[d.name] = sc
            if look is not None:
                look.mkdir(parents=True, exist_ok=True)
                panels = [ImageOps.exif_transpose(Image.open(d / "org1.jpg")).convert("RGB"), Image.open(d / "tex1.jpg").convert("RGB"), Image.fromarray(tex)]
                pw = 480
                ph = max(1, round(pw * panels[1].height / panels[1].width))
                row = np.concatenate([np.asarray(im.resize((pw, ph), Image.BILINEAR)) for im in panels], 1)
                Image.fromarray(row).save(look / f"authors_{d.name}.jpg", quality=90)
    if not per:
        return {"authors_skipped": f"no scene with org1.jpg, msk.png and tex1.jpg in {AUTHORS}"}
    mean = lambda k: round(float(np.mean([v[k] for v in per.values()])), 4)  # noqa: E731
    return {
        "authors_scenes": per,
        "authors_l1_gain": mean("l1_gain"),
        "authors_l1_gain_photo": mean("l1_gain_photo"),
        "authors_clipped": mean("clipped"),
        "authors_clipped_authors": mean("clipped_authors"),
        "authors_targets_met": f"{sum(v['target_met'] for v in per.values())}/{len(per)}",
    }


def _affine_fit(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(H, W, 3) a mapped onto b by the least-squares gain and offset of each channel on w."""
    out = np.empty_like(a)
    for c in range(3):
        A = np.stack([a[..., c][w], np.ones(int(w.sum()))], 1)
        k, *_ = np.linalg.lstsq(A, b[..., c][w], rcond=None)
        out[..., c] = a[..., c] * k[0] + k[1]
    return out


def _test_photo(w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """A real photo resized to w×h when ../shared/photos is there (else a procedural sky), with
    a mask: water below a wavy shoreline at ~55% of the height and a boat-like hole."""
    import cv2

    src = SHARED / "photos" / "lomiri-Bridge_by_Sander_Klootwijk.jpg"
    if src.is_file():
        from stillwave.io import load_photo

        img = load_photo(src)
    else:
        from stillwave_train.reflect.dataset import procedural_sky

        img = procedural_sky(0)
    img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA if img.shape[1] > w else cv2.INTER_LINEAR)
    xs = np.arange(w)
    edge = (0.55 + 0.03 * np.sin(xs / w * 9.0) + 0.01 * np.sin(xs / w * 53.0)) * h
    mask = np.where(np.arange(h)[:, None] >= edge[None, :], 255, 0).astype(np.uint8)
    cv2.ellipse(mask, (w // 3, int(h * 0.8)), (w // 20, h // 40), 0, 0, 360, 0, -1)
    return img, mask


def child(w: int, h: int, runs: int, weights: str | None) -> None:
    import torch

    from stillwave.masks import water_fraction
    from stillwave.reflect.build import load_net
    from stillwave.reflect.infer import predict_reflection

    net = load_net(weights)
    img, mask = _test_photo(640, 480)
    predict_reflection(img, mask, net)  # warm-up
    img, mask = _test_photo(w, h)

    def once() -> float:
        t0 = time.perf_counter()
        tex = predict_reflection(img, mask, net)
        dt = time.perf_counter() - t0
        assert tex.shape == (h, w, 3)
        return dt

    times = repeat(once, runs)
    rss = peak_rss_mb()
    print(json.dumps({"times": times, "peak_rss_mb": rss, "threads": torch.get_num_threads(), "water_fraction": water_fraction(mask)}))


def speed(w: int, h: int, runs: int, weights: str | None) -> dict:
    cmd = [sys.executable, "-m", "bench.reflect", "--child", f"{w}x{h}", "--repeat", str(runs)] + (["--weights", str(weights)] if weights else [])
    # Passive OpenMP waiting: on cores shared with other jobs, spinning threads burn the time
    # the other thread needs (measured here: 2.5x the CPU time, 2.4x the wall time).
    env = {**os.environ, "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "PASSIVE")}
    out = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    if out.returncode:
        raise SystemExit(f"speed child failed:\n{out.stderr[-3000:]}")
    r = json.loads(out.stdout.strip().splitlines()[-1])
    t = spread(r["times"])
    key = f"{w}x{h}"
    return {
        f"seconds_{key}": round(t["median"], 2),
        f"seconds_{key}_min_max": [round(t["min"], 2), round(t["max"], 2)],
        f"seconds_{key}_spread": t,
        f"peak_rss_mb_{key}": round(r["peak_rss_mb"], 1),
        f"water_fraction_{key}": round(r["water_fraction"], 3),
        "torch_threads": r["threads"],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=REPO / "data" / "reflect")
    ap.add_argument("--weights", type=str, default=None)
    ap.add_argument("--repeat", type=int, default=MIN_RUNS, help=f"timed runs per size (at least {MIN_RUNS})")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--8k", dest="eightk", action="store_true", help="also time a 7680×4320 photo")
    ap.add_argument("--skip-quality", action="store_true")
    ap.add_argument("--skip-speed", action="store_true")
    ap.add_argument("--skip-authors", action="store_true", help="skip the scenes of ../shared/authors-demo")
    ap.add_argument("--photo-share", type=float, default=None,
                    help="ReflectSettings.photo_share (default: ReflectSettings' own): the share of the texture "
                         "taken from the de-rippled photo; also scored on the held-out pairs")
    ap.add_argument("--photo-blur", type=float, default=None,
                    help="ReflectSettings.photo_blur (default: ReflectSettings' own), px per 1024 of the height")
    ap.add_argument("--dim-channel", type=float, default=None,
                    help="ReflectSettings.dim_channel (default: ReflectSettings' own; 0 = off): dim channels take the "
                         "luminance's structure; also scored on the held-out pairs")
    ap.add_argument(
        "--look", type=Path, default=None,
        help="write photo | authors' texture | ours per authors' scene into this folder (e.g. bench/results/look; never commit it)",
    )
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        w, h = (int(v) for v in args.child.split("x"))
        child(w, h, args.repeat, args.weights)
        return 0
    import torch

    from stillwave.provenance import sha256_file
    from stillwave.reflect.build import DEFAULT_WEIGHTS

    wpath = Path(args.weights) if args.weights else DEFAULT_WEIGHTS
    res: dict = {
        "bench": "reflect",
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {**machine(), "torch": torch.__version__, "load_avg_1min": round(os.getloadavg()[0], 2)},
        "weights_sha256": sha256_file(wpath)[:16],
        # the texture's settings (the weights are recorded above; threads apart)
        "infer_settings": {k: v for k, v in vars(_settings(args.photo_share, args.photo_blur, args.dim_channel)).items()
                           if k not in ("weights", "check_sha256", "threads")},
        "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip(),
    }
    if not args.skip_quality:
        res.update(quality(args))
        res["network_beats_baselines"] = bool(res["l1_heldout"] < min(res["l1_identity"], res["l1_blur"]))
    if not args.skip_authors:
        res.update(authors(args.weights, args.look, args.photo_share, args.photo_blur, args.dim_channel))
    if not args.skip_speed:
        res.update(speed(4032, 3024, args.repeat, args.weights))
        if args.eightk:
            res.update(speed(7680, 4320, MIN_RUNS, args.weights))
    res["load_avg_1min_end"] = round(os.getloadavg()[0], 2)
    emit(res, "reflect")
    return 0


if __name__ == "__main__":
    sys.exit(main())
