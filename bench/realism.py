"""Does the fitted water look like the photo? The paper's own scenes as the yardstick.

For every scene of ../shared/authors-demo (first parameter set; skipped, saying so, when the
folder is absent):

* the reference still: the authors' mask, reflection texture and parameters;
* the fitted still: the authors' mask and texture, our fit (`stillwave fit`, a subprocess, so the
  budget covers what a user waits for; extra fit options with --fit-args);
* the automatic still: our own segment + reflect + fit from the photo alone (--no-auto skips it);

all rendered at time 0 with the video's settings (RenderSettings(): 512² FFT grid) at the photo's
size, or with the longest side at most --max-side. Per scene: the energies (`full` with the
default detail weight, the search's 128² grid, and `full256`), the parameters, the horizon row of
each camera (and the open-water row the horizon prior aims at, fit/priors.py), and the figures of
../shared/tools/realism_judge.py for each still. A contact sheet photo | reference | fitted
| automatic per scene goes to --out (default bench/results/realism/, git-ignored: these images
are the authors' and must never be committed). The last line is JSON with per-scene and mean
figures, the fitted still's targets per scene (``targets_met``: detail, tone, horizon against the
authors' still), the automatic still's (``auto_targets_met``: aniso_ratio >= half the authors'
still's, |log grad_ratio| <= max(|log the reference's|, log 1.25), lowpass >= the reference's
- 0.05), the load average and the fits' CPU seconds (on a loaded machine compare variants with
--max-evals, not with the budget).

    python -m bench.realism [--scenes 1,8_1] [--budget 60] [--max-evals N] [--fit-args "..."]
                            [--max-side 1024] [--no-auto] [--out DIR] [--work DIR] [--tag NAME]

With --photos NAME,... (or all), the water photos of ../shared/photos instead: the automatic
pipeline alone (there is no reference), rendered with our own mask and judged inside the hand
mask of bench/segment_masks.json (water polygons; ignored and not-water parts left out), with the
IoU of our mask against it. Sheets photo | automatic, JSON realism-photos[-TAG].json.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import resource
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bench._common import REPO, SHARED, emit, machine

DEMO = SHARED / "authors-demo"
JUDGE = SHARED / "tools" / "realism_judge.py"
SCENES = ("1", "8_1", "8_3", "9b_1", "10a")


def _judge_module():
    spec = importlib.util.spec_from_file_location("realism_judge", JUDGE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _sw(*args: str, env=None, check=True) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "stillwave", *args]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if check and r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-3000:]}")
    return r


#: extra options for `stillwave reflect` in the automatic pipeline (--reflect-args), part of its stamp
REFLECT_ARGS: list = []


def _auto_stamp() -> dict:
    """What made an automatic mask and texture: the hashes of the segment and reflect code and of
    every weights file. A kept mask/texture is reused only while these are unchanged, so a change of
    code or weights is measured, never a cached result of the previous version."""
    import hashlib

    pkg = REPO / "src" / "stillwave"
    out = {}
    for path in sorted([*(pkg / "segment").rglob("*.py"), *(pkg / "reflect").rglob("*.py"), *(pkg / "weights").glob("*.safetensors")]):
        out[str(path.relative_to(pkg))] = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    out["reflect_args"] = " ".join(REFLECT_ARGS)
    return out


#: The inputs of a fit: (mask, texture), each the authors' or ours.
INPUTS = {"authors": ("authors", "authors"), "auto": ("ours", "ours"), "our_mask": ("ours", "authors"),
          "our_texture": ("authors", "ours")}


def _make_scene(d: Path, folder: Path, inputs: str) -> None:
    """A fresh scene folder (no parameters: every fit starts from the defaults, as a user's first
    does) with the mask and texture of ``inputs`` (INPUTS): the authors' or our own segment +
    reflect, made in the scene's -auto-src folder and reused while the code and weights that made
    them are unchanged (_auto_stamp)."""
    from stillwave.scene import MASK_FILE, REFLECTION_FILE

    args = ["scene", str(folder / "org1.jpg"), "-o", str(d), "--force"]
    mask_from, texture_from = INPUTS[inputs]
    if mask_from == texture_from == "authors":
        _sw(*args, "--mask", str(folder / "msk.png"), "--reflection", str(folder / "tex1.jpg"))
        return
    src = d.with_name(f"{folder.name}-auto-src")
    stamp = _auto_stamp()
    made = src / "made-by.json"
    kept = (src / MASK_FILE).is_file() and (src / REFLECTION_FILE).is_file() and made.is_file()
    if not (kept and json.loads(made.read_text()) == stamp):
        _sw("scene", str(folder / "org1.jpg"), "-o", str(src), "--force")
        _sw("segment", str(src))
        _sw("reflect", str(src), *REFLECT_ARGS)
        made.write_text(json.dumps(stamp))
    mask = src / MASK_FILE if mask_from == "ours" else folder / "msk.png"
    texture = src / REFLECTION_FILE if texture_from == "ours" else folder / "tex1.jpg"
    _sw(*args, "--mask", str(mask), "--reflection", str(texture))


def _fit(d: Path, budget: float, max_evals: int | None, seed: int, extra: list[str]) -> dict:
    """Run `stillwave fit` (a subprocess: the budget covers what a user waits for) and return its
    summary, with the process's wall and CPU seconds and the load average."""
    args = ["fit", str(d), "--budget-seconds", str(budget), "--seed", str(seed), "--quiet", *extra]
    if max_evals:
        args += ["--max-evals", str(max_evals)]
    load0 = os.getloadavg()[0]
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = _sw(*args)
    wall = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = json.loads(r.stdout.strip().splitlines()[-1])
    out["wall_seconds_process"] = round(wall, 2)
    out["cpu_seconds_process"] = round((c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime), 2)
    out["load_avg_1min"] = [round(load0, 1), round(os.getloadavg()[0], 1)]
    return out


def _kept_fit(d: Path) -> dict | None:
    """The summary of a finished fit already in ``d`` (--keep-fits), or None."""
    from stillwave.scene import Scene

    if not (d / "scene.json").is_file():
        return None
    sc = Scene.open(d)
    if not sc.fit_done():
        return None
    f = sc.fit
    return {k: f.get(k) for k in ("energy", "dists", "hist", "evals", "seconds", "optimizer")} | {"kept": True}


def _still(images, params, size, settings):
    from stillwave.render import render_frame

    return render_frame(images, params, 0.0, size=size, settings=settings)


def _horizon_row(params, height: int) -> float:
    from stillwave.render import horizon_v

    return float(horizon_v(params) * height)


def _energies(images, params_by_name: dict, backbone) -> dict:
    from stillwave.fit.energy import FINE_SHARE, Energy

    out: dict = {}
    for variant in ("full", "full256"):  # with the fit's default detail term (crop and shown-scale windows)
        en = Energy(images, variant, backbone=backbone, fine_share=FINE_SHARE)
        for name, p in params_by_name.items():
            out[f"{name}_energy_{variant}"] = round(float(en([p]).energy[0]), 4)
    return out


def _sheet(path: Path, images: list[np.ndarray], labels: list[str], height: int = 420) -> None:
    from PIL import Image, ImageDraw

    tiles = []
    for im, lab in zip(images, labels):
        pil = Image.fromarray(im)
        pil = pil.resize((max(1, round(pil.width * height / pil.height)), height), Image.LANCZOS)
        ImageDraw.Draw(pil).text((6, 6), lab, fill=(255, 255, 0))
        tiles.append(pil)
    sheet = Image.new("RGB", (sum(t.width for t in tiles) + 4 * (len(tiles) - 1), height), (0, 0, 0))
    x = 0
    for t in tiles:
        sheet.paste(t, (x, 0))
        x += t.width + 4
    sheet.save(path)


def _geom(p) -> dict:
    return {k: round(getattr(p, k), 3) for k in ("windspeed", "winddir", "choppiness", "height", "angle", "fov", "patch_size")}


def run_scene(name: str, args, judge, backbone) -> dict:
    from PIL import Image

    from stillwave.params import load_params_file
    from stillwave.render import RenderSettings, SceneImages
    from stillwave.scene import Scene

    folder = DEMO / name
    work = Path(args.work)
    d_fit = work / f"{name}-authors"
    ref = load_params_file(str(folder / "config.json"))[0]
    fit = _kept_fit(d_fit) if args.keep_fits else None
    if fit is None:
        _make_scene(d_fit, folder, "authors")
        fit = _fit(d_fit, args.budget, args.max_evals, args.seed, shlex.split(args.fit_args))
    sc = Scene.open(d_fit)
    fitted = sc.params()[0]
    photo, mask = sc.photo(), sc.mask()
    h0, w0 = mask.shape
    scale = min(1.0, args.max_side / max(h0, w0)) if args.max_side else 1.0
    w, h = max(16, round(w0 * scale)), max(16, round(h0 * scale))
    full_images = SceneImages.from_arrays(photo, mask, sc.reflection())
    images = full_images.resized(w, h) if (w, h) != (w0, h0) else full_images
    settings = RenderSettings()  # the video's: 512² grid
    stills = {"reference": _still(images, ref, (w, h), settings), "fitted": _still(images, fitted, (w, h), settings)}
    row: dict = {"scene": name, "size": [w, h], "fit": fit, "ref_params": _geom(ref), "fit_params": _geom(fitted)}
    row["fit_camera_prior"] = (sc.fit or {}).get("camera_prior")
    auto_p = None
    if not args.no_auto:
        d_auto = work / f"{name}-auto"
        row["auto_fit"] = _kept_fit(d_auto) if args.keep_fits else None
        if row["auto_fit"] is None:
            _make_scene(d_auto, folder, "auto")
            row["auto_fit"] = _fit(d_auto, args.budget, args.max_evals, args.seed, shlex.split(args.fit_args))
        sa = Scene.open(d_auto)
        auto_p = sa.params()[0]
        ai = SceneImages.from_arrays(sa.photo(), sa.mask(), sa.reflection())
        ai = ai.resized(w, h) if ai.size != (w, h) else ai
        stills["automatic"] = _still(ai, auto_p, (w, h), settings)
        row["auto_params"] = _geom(auto_p)
    for inputs in ("our_mask", "our_texture") if args.cross else ():
        # which input sends the fit astray: one of the two ours, the other the authors'
        d_x = work / f"{name}-{inputs}"
        row[f"{inputs}_fit"] = _kept_fit(d_x) if args.keep_fits else None
        if row[f"{inputs}_fit"] is None:
            _make_scene(d_x, folder, inputs)
            row[f"{inputs}_fit"] = _fit(d_x, args.budget, args.max_evals, args.seed, shlex.split(args.fit_args))
        sx = Scene.open(d_x)
        px = sx.params()[0]
        xi = SceneImages.from_arrays(sx.photo(), sx.mask(), sx.reflection())
        stills[inputs] = _still(xi.resized(w, h) if xi.size != (w, h) else xi, px, (w, h), settings)
        row[f"{inputs}_params"] = _geom(px)
    out = Path(args.out)
    tmp = out / "_tmp" / (args.tag or "untagged")  # runs with other tags may share --out
    tmp.mkdir(parents=True, exist_ok=True)
    pp, mp = tmp / f"{name}-photo.png", tmp / f"{name}-mask.png"
    photo_small = np.asarray(Image.fromarray(photo).resize((w, h), Image.BILINEAR))
    Image.fromarray(photo_small).save(pp)
    Image.fromarray(mask).resize((w, h), Image.BILINEAR).save(mp)  # the judge uses the authors' mask throughout
    for k, im in stills.items():
        rp = tmp / f"{name}-{k}.png"
        Image.fromarray(im).save(rp)
        row[f"judge_{k}"] = {kk: round(v, 4) for kk, v in judge.judge(str(pp), str(rp), str(mp)).items()}
    row.update(_energies(full_images, {"ref": ref, "fit": fitted}, backbone))
    from stillwave.fit.priors import open_water_top

    row["ref_horizon_row"] = round(_horizon_row(ref, h0), 1)
    row["fit_horizon_row"] = round(_horizon_row(fitted, h0), 1)
    row["horizon_delta_frac"] = round((row["fit_horizon_row"] - row["ref_horizon_row"]) / h0, 4)
    top = open_water_top(mask)
    row["open_water_row"] = None if top is None else round(top * h0, 1)
    if auto_p is not None:
        row["auto_horizon_row"] = round(_horizon_row(auto_p, h0), 1)
        row["auto_horizon_delta_frac"] = round((row["auto_horizon_row"] - row["ref_horizon_row"]) / h0, 4)
    tag = f"-{args.tag}" if args.tag else ""
    labels = ["photo", "reference (authors' params)", f"fitted{tag}"] + [
        {"automatic": "automatic", "our_mask": "our mask, authors' texture",
         "our_texture": "authors' mask, our texture"}[k] for k in stills if k not in ("reference", "fitted")]
    _sheet(out / f"{name}{tag}.png", [photo_small, *stills.values()], labels)
    jr, jf = row["judge_reference"], row["judge_fitted"]
    row["ref_grad_ratio"], row["fit_grad_ratio"] = jr["grad_ratio"], jf["grad_ratio"]
    row["ref_lowpass_corr"], row["fit_lowpass_corr"] = jr["lowpass_corr"], jf["lowpass_corr"]
    row["fit_lowpass_delta"] = round(jf["lowpass_corr"] - jr["lowpass_corr"], 4)
    row["ref_aniso_ratio"], row["fit_aniso_ratio"] = jr.get("aniso_ratio"), jf.get("aniso_ratio")
    if auto_p is not None:
        ja = row["judge_automatic"]
        row["auto_grad_ratio"] = ja["grad_ratio"]
        row["auto_lowpass_delta"] = round(ja["lowpass_corr"] - jr["lowpass_corr"], 4)
        row["auto_aniso_ratio"] = ja.get("aniso_ratio")
        # the photo-alone targets: the automatic still against the authors' still
        lga = abs(math.log(max(ja["grad_ratio"], 1e-9)))
        row["auto_target_aniso"] = bool(ja["aniso_ratio"] >= 0.5 * jr["aniso_ratio"])
        row["auto_target_grad"] = bool(lga <= max(abs(math.log(max(jr["grad_ratio"], 1e-9))), math.log(1.25)) + 1e-12)
        row["auto_target_lowpass"] = bool(row["auto_lowpass_delta"] >= -0.05)
        row["auto_targets_met"] = row["auto_target_aniso"] and row["auto_target_grad"] and row["auto_target_lowpass"]
    row["seconds_fit"] = fit["seconds"]
    # the targets
    lg = abs(math.log(max(row["fit_grad_ratio"], 1e-9)))
    row["target_grad"] = bool(lg <= max(abs(math.log(max(row["ref_grad_ratio"], 1e-9))), math.log(1.25)) + 1e-12)
    row["target_lowpass"] = bool(row["fit_lowpass_delta"] >= -0.05)
    row["target_horizon"] = bool(abs(row["horizon_delta_frac"]) <= 0.02)
    wall = fit.get("wall_seconds_process")
    row["target_budget"] = None if wall is None else bool(wall <= args.budget + 1.0)
    # the look-alike targets (the budget one depends on the machine's load: reported apart)
    row["targets_met"] = row["target_grad"] and row["target_lowpass"] and row["target_horizon"]
    return row


def _hand_mask(name: str, shape) -> np.ndarray | None:
    """The hand mask of ../shared/photos/NAME as bench/segment.py rasterises it: 1 water, 0 not, 255 ignored."""
    spec = json.loads((REPO / "bench" / "segment_masks.json").read_text())["photos"].get(name)
    if spec is None:
        return None
    from bench.segment import hand_mask

    if list(spec["size"]) != [shape[1], shape[0]]:
        raise SystemExit(f"{name} is {shape[1]}x{shape[0]}, its polygons were drawn on {spec['size']}")
    return hand_mask(spec, shape)


def run_photo(name: str, args, judge) -> dict:
    """One water photo of ../shared/photos through the automatic pipeline, judged in the hand mask."""
    from PIL import Image

    from stillwave.masks import is_water
    from stillwave.render import RenderSettings, SceneImages
    from stillwave.scene import Scene

    src = SHARED / "photos" / name
    d = Path(args.work) / f"photo-{Path(name).stem}-auto"
    fit = _kept_fit(d) if args.keep_fits else None
    if fit is None:
        _sw("scene", str(src), "-o", str(d), "--force")
        _sw("segment", str(d))
        _sw("reflect", str(d), *REFLECT_ARGS)
        fit = _fit(d, args.budget, args.max_evals, args.seed, shlex.split(args.fit_args))
    sc = Scene.open(d)
    p = sc.params()[0]
    photo, ours = sc.photo(), sc.mask()
    hand = _hand_mask(name, photo.shape[:2])
    h0, w0 = ours.shape
    scale = min(1.0, args.max_side / max(h0, w0)) if args.max_side else 1.0
    w, h = max(16, round(w0 * scale)), max(16, round(h0 * scale))
    images = SceneImages.from_arrays(photo, ours, sc.reflection())
    images = images.resized(w, h) if (w, h) != (w0, h0) else images
    still = _still(images, p, (w, h), RenderSettings())
    tmp = Path(args.out) / "_tmp" / (args.tag or "untagged")
    tmp.mkdir(parents=True, exist_ok=True)
    stem = Path(name).stem
    pp, mp, rp = tmp / f"{stem}-photo.png", tmp / f"{stem}-handmask.png", tmp / f"{stem}-automatic.png"
    photo_small = np.asarray(Image.fromarray(photo).resize((w, h), Image.BILINEAR))
    Image.fromarray(photo_small).save(pp)
    Image.fromarray(((hand == 1) * 255).astype(np.uint8)).resize((w, h), Image.NEAREST).save(mp)
    Image.fromarray(still).save(rp)
    row: dict = {"photo": name, "size": [w, h], "fit": fit, "auto_params": _geom(p)}
    row["judge_automatic"] = {k: round(v, 4) for k, v in judge.judge(str(pp), str(rp), str(mp)).items()}
    scored = hand != 255
    a, b = is_water(ours), hand == 1
    row["mask_iou"] = round(float((a & b & scored).sum() / max(1, ((a | b) & scored).sum())), 4)
    row["auto_grad_ratio"] = row["judge_automatic"]["grad_ratio"]
    row["auto_lowpass_corr"] = row["judge_automatic"]["lowpass_corr"]
    row["auto_aniso_ratio"] = row["judge_automatic"]["aniso_ratio"]
    row["aniso_at_least_half"] = bool(row["auto_aniso_ratio"] >= 0.5)
    row["auto_horizon_row_frac"] = round(_horizon_row(p, 1), 4)
    lg = abs(math.log(max(row["auto_grad_ratio"], 1e-9)))
    row["grad_within_25pct"] = bool(lg <= math.log(1.25) + 1e-12)
    tag = f"-{args.tag}" if args.tag else ""
    _sheet(Path(args.out) / f"photo-{stem}{tag}.png", [photo_small, still], ["photo", f"automatic{tag} (our mask)"])
    return row


def main_photos(args, judge) -> int:
    spec = json.loads((REPO / "bench" / "segment_masks.json").read_text())["photos"]
    names = sorted(spec) if args.photos == "all" else args.photos.split(",")
    rows = []
    for name in names:
        if not (SHARED / "photos" / name).is_file():
            print(f"skipped {name}: not in {SHARED / 'photos'}", file=sys.stderr)
            continue
        t0 = time.perf_counter()
        row = run_photo(name, args, judge)
        row["seconds_photo"] = round(time.perf_counter() - t0, 1)
        rows.append(row)
        print(json.dumps({k: row[k] for k in ("photo", "auto_grad_ratio", "auto_lowpass_corr", "auto_aniso_ratio",
                                              "mask_iou", "auto_params", "seconds_photo")} | {"evals": row["fit"].get("evals")}),
              flush=True)
    mean = ({k: round(float(np.mean([r[k] for r in rows])), 4)
             for k in ("auto_grad_ratio", "auto_lowpass_corr", "auto_aniso_ratio", "mask_iou")} if rows else {})
    summary = {"tag": args.tag, "fit_args": args.fit_args, "reflect_args": args.reflect_args, "budget": args.budget, "max_evals": args.max_evals,
               "max_side": args.max_side, "machine": machine(), "load_avg": os.getloadavg(), "n": len(rows),
               "grad_within_25pct": sum(r["grad_within_25pct"] for r in rows),
               "aniso_at_least_half": sum(r["aniso_at_least_half"] for r in rows), "mean": mean,
               "photos": {r["photo"]: r for r in rows}}
    emit(summary, "realism-photos", Path(args.out) / f"realism-photos{'-' + args.tag if args.tag else ''}.json")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--budget", type=float, default=60.0, help="--budget-seconds of each fit (default 60)")
    ap.add_argument("--max-evals", type=int, default=None, help="also cap each fit's evaluations (for comparisons on a loaded machine)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fit-args", default="", help="extra options for `stillwave fit`, quoted")
    ap.add_argument("--reflect-args", default="", help="extra options for `stillwave reflect` in the automatic "
                                                     "pipeline, quoted (e.g. \"--weights FILE\")")
    ap.add_argument("--max-side", type=int, default=0, help="render the stills with this longest side (0: the photo's size)")
    ap.add_argument("--keep-fits", action="store_true", help="reuse the finished fits already in the scene folders")
    ap.add_argument("--no-auto", action="store_true", help="skip the automatic pipeline (segment + reflect + fit)")
    ap.add_argument("--cross", action="store_true",
                    help="also fit with our mask and the authors' texture, and with the authors' mask and our texture")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "realism"))
    ap.add_argument("--work", default=None, help="scene folders (default OUT/scenes)")
    ap.add_argument("--tag", default="", help="name of this variant (sheet file names, the JSON)")
    ap.add_argument("--backbone", default="auto")
    ap.add_argument("--photos", default="", help="the water photos of ../shared/photos (comma list or 'all') instead of the authors' scenes")
    args = ap.parse_args(argv)
    REFLECT_ARGS[:] = shlex.split(args.reflect_args)
    if args.photos:
        args.work = args.work or str(Path(args.out) / "scenes")
        Path(args.out).mkdir(parents=True, exist_ok=True)
        if not (SHARED / "photos").is_dir():
            print(json.dumps({"skipped": f"{SHARED / 'photos'} absent"}))
            return 0
        return main_photos(args, _judge_module())
    if not DEMO.is_dir():
        print(f"skipped: {DEMO} is absent (the authors' demo scenes are not in this checkout)", file=sys.stderr)
        print(json.dumps({"skipped": f"{DEMO} absent"}))
        return 0
    args.work = args.work or str(Path(args.out) / "scenes")
    Path(args.out).mkdir(parents=True, exist_ok=True)
    from stillwave.fit.dists import load_backbone

    judge = _judge_module()
    backbone = load_backbone(args.backbone)
    rows = []
    for name in args.scenes.split(","):
        t0 = time.perf_counter()
        row = run_scene(name, args, judge, backbone)
        row["seconds_scene"] = round(time.perf_counter() - t0, 1)
        rows.append(row)
        brief = {k: row.get(k) for k in ("scene", "ref_grad_ratio", "fit_grad_ratio", "ref_lowpass_corr", "fit_lowpass_corr",
                                         "fit_lowpass_delta", "ref_horizon_row", "fit_horizon_row", "horizon_delta_frac",
                                         "ref_energy_full", "fit_energy_full", "ref_energy_full256", "fit_energy_full256",
                                         "seconds_fit", "target_grad", "target_lowpass", "target_horizon", "targets_met",
                                         "auto_grad_ratio", "auto_lowpass_delta", "auto_horizon_delta_frac",
                                         "ref_aniso_ratio", "fit_aniso_ratio", "auto_aniso_ratio", "auto_targets_met")}
        brief["evals"] = row["fit"].get("evals")
        brief["cpu_seconds_fit"] = row["fit"].get("cpu_seconds_process")
        brief["load_avg_1min"] = row["fit"].get("load_avg_1min")
        brief["fit_params"] = row["fit_params"]
        print(json.dumps(brief), flush=True)
    for r in rows:
        r["cpu_seconds_fit"] = r["fit"].get("cpu_seconds_process")
    keys = ("fit_grad_ratio", "ref_grad_ratio", "fit_lowpass_delta", "auto_grad_ratio", "auto_lowpass_delta", "seconds_fit",
            "ref_aniso_ratio", "fit_aniso_ratio", "auto_aniso_ratio",
            "cpu_seconds_fit", "horizon_delta_frac", "auto_horizon_delta_frac", "fit_energy_full", "ref_energy_full", "fit_energy_full256", "ref_energy_full256")
    mean = {k: round(float(np.mean([r[k] for r in rows])), 4) for k in keys
            if all(r.get(k) is not None for r in rows)}  # a kept fit has no CPU seconds
    mean["abs_log_fit_grad_ratio"] = round(float(np.mean([abs(math.log(r["fit_grad_ratio"])) for r in rows])), 4)
    mean["abs_horizon_delta_frac"] = round(float(np.mean([abs(r["horizon_delta_frac"]) for r in rows])), 4)
    targets = {t: sum(bool(r.get(t)) for r in rows) for t in ("target_grad", "target_lowpass", "target_horizon", "target_budget",
                                                          "targets_met", "auto_target_aniso", "auto_target_grad",
                                                          "auto_target_lowpass", "auto_targets_met")}
    summary = {"tag": args.tag, "fit_args": args.fit_args, "reflect_args": args.reflect_args, "budget": args.budget, "max_evals": args.max_evals,
               "max_side": args.max_side, "machine": machine(), "load_avg": os.getloadavg(), "targets_met_of": len(rows), **targets,
               "mean": mean, "scenes": {r["scene"]: r for r in rows}}
    emit(summary, "realism", Path(args.out) / f"realism{'-' + args.tag if args.tag else ''}.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
