"""Benchmark of the parameter search: energy variants, optimisers, the paper's cuckoo search.

    python -m bench.fit [--stage all|variants|fit|default|cuckoo|report] [--budget 60] [--quick]

``--stage default`` runs only the default optimiser (60 s per scene, all scenes, 3 seeds) and prints
the summary with the cuckoo references: the run that checks the targets.

Fairness rules:
- references (the truth's energy, the cuckoo runs) are keyed on the sha256 of the code and data
  they depend on (renderer, energy, DISTS, histogram, colour solve, parameters, the DISTS weights,
  the scene's images: ``reference_key``) and are recomputed, or left out of the summary, when the
  key changes;
- every method starts from the same point, START: 0.42 of the search box in unit
  coordinates (geometry; the centre is syn-rough-low's winddir) with Params()'s colours, which is
  none of the synthetic truths;
- the truth is scored as the candidates are: its colours solved by least squares
  (energy_true_params; energy_true_params_own_colors keeps the old figure);
- default vs cuckoo is judged on what both optimised (the search's cheap energy of their
  results, search_energy) and also on ``full`` (the default's refinement optimised full-bf16,
  the cuckoo search did not: cuckoo_full_note);
- every (scene, optimiser) runs with --seeds seeds (3): median and spread;
- parameter error in unit coordinates per geometry parameter, bounded on the synthetic scenes:
  median over seeds of the mean error <= PARAM_ERROR_BOUND;
- the real-photo scenes: ../shared/photos/NAME with the hand mask of bench/segment_masks.json,
  the reflection texture the photo mirrored at the shoreline (the reflect stage does not run:
  scene_source / reflect_stage in the summary).

Scenes: 6 synthetic ones rendered by our renderer from known parameters with a wave seed and time
different from the search's (calm to rough water, low to high camera), and the real photos of
../shared/photos that have hand-made masks in bench/segment_masks.json (reflection texture: the
photo mirrored at the shoreline). Stages write bench/results/fit_<stage>.json so they can run
separately; ``report`` (and ``all``) prints the summary as the last line, one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from bench._common import REPO, SHARED, machine
from stillwave.masks import is_water
from stillwave.params import GEOMETRY_NAMES, SPEC_BY_NAME, Params

RESULTS = REPO / "bench" / "results"

#: (name, truth, backdrop seed): calm to rough, low to high camera
SYNTHETIC = [
    ("syn-calm-low", dict(windspeed=2.5, winddir=30, choppiness=0.4, height=2.0, angle=86, fov=55, patch_size=400,
                          oc_r=0.06, oc_g=0.15, oc_b=0.20, sh0_r=1.4, sh0_g=1.6, sh0_b=1.9,
                          sh1z_r=0.2, sh1z_g=0.2, sh1z_b=0.25, sh1y_r=0.6, sh1y_g=0.6, sh1y_b=0.7), 1),
    ("syn-calm-high", dict(windspeed=4.0, winddir=120, choppiness=0.8, height=35.0, angle=72, fov=60, patch_size=900,
                           oc_r=0.05, oc_g=0.12, oc_b=0.18, sh0_r=1.2, sh0_g=1.4, sh0_b=1.7,
                          sh1x_r=-0.3, sh1x_g=-0.2, sh1x_b=-0.2, sh1y_r=0.1, sh1y_g=0.15, sh1y_b=0.2), 2),
    ("syn-moderate", dict(windspeed=8.0, winddir=60, choppiness=1.2, height=8.0, angle=82, fov=60, patch_size=600,
                          oc_r=0.08, oc_g=0.18, oc_b=0.24, sh0_r=1.3, sh0_g=1.5, sh0_b=1.8,
                          sh1z_r=-0.2, sh1z_g=-0.1, sh1z_b=0.0, sh1y_r=0.5, sh1y_g=0.45, sh1y_b=0.4), 3),
    ("syn-rough-low", dict(windspeed=18.0, winddir=90, choppiness=1.8, height=4.0, angle=88, fov=50, patch_size=1200,
                           oc_r=0.04, oc_g=0.10, oc_b=0.14, sh0_r=1.1, sh0_g=1.2, sh0_b=1.4,
                          sh1x_r=0.3, sh1x_g=0.3, sh1x_b=0.35, sh1y_r=0.0, sh1y_g=0.05, sh1y_b=0.1), 4),
    ("syn-rough-high", dict(windspeed=25.0, winddir=150, choppiness=2.2, height=55.0, angle=68, fov=70, patch_size=1800,
                            oc_r=0.07, oc_g=0.14, oc_b=0.19, sh0_r=1.5, sh0_g=1.5, sh0_b=1.6,
                          sh1z_r=0.4, sh1z_g=0.3, sh1z_b=0.2, sh1y_r=0.7, sh1y_g=0.6, sh1y_b=0.5), 5),
    ("syn-mid-wide", dict(windspeed=12.0, winddir=10, choppiness=1.0, height=18.0, angle=78, fov=80, patch_size=800,
                          oc_r=0.10, oc_g=0.16, oc_b=0.20, sh0_r=1.6, sh0_g=1.6, sh0_b=1.7,
                          sh1x_r=-0.1, sh1z_g=0.1, sh1y_r=0.2, sh1y_g=0.3, sh1y_b=0.4), 6),
]


def synthetic_scenes(width=480, height=320):
    from stillwave.fit.synthetic import procedural_backdrop, synthetic_scene

    out = []
    for name, truth, seed in SYNTHETIC:
        p = Params().replace(**truth)
        images = synthetic_scene(p, procedural_backdrop(width, height, seed))[0]
        out.append((name, images, p))
    return out


def mirror_reflection(photo: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The photo mirrored at each column's shoreline (the paper's dataset approximation)."""
    h, w = mask.shape
    refl = photo.copy()
    water = is_water(mask)
    for x in range(w):
        rows = np.nonzero(water[:, x])[0]
        if len(rows) == 0:
            continue
        b = rows[0]
        ys = np.arange(b, h)
        src = np.clip(2 * b - ys - 1, 0, h - 1)
        refl[ys, x] = photo[src, x]
    return refl


def real_scenes(max_width=640):
    import cv2

    from stillwave.io import load_photo
    from stillwave.render import SceneImages

    spec = json.loads((REPO / "bench" / "segment_masks.json").read_text())["photos"]
    out = []
    for name, m in spec.items():
        f = SHARED / "photos" / name
        if not f.is_file():
            print(f"skip {name}: {f} not found", file=sys.stderr)
            continue
        photo = load_photo(f)
        h, w = photo.shape[:2]
        mask = np.zeros((h, w), np.uint8)
        for poly in m["water"]:
            cv2.fillPoly(mask, [np.array(poly, np.int32)], 255)
        for poly in m.get("not_water", []):
            cv2.fillPoly(mask, [np.array(poly, np.int32)], 0)
        s = min(1.0, max_width / w)
        if s < 1:
            size = (int(round(w * s)), int(round(h * s)))
            photo = cv2.resize(photo, size, interpolation=cv2.INTER_AREA)
            mask = cv2.resize(mask, size, interpolation=cv2.INTER_AREA)
        out.append(("real-" + Path(name).stem, SceneImages.from_arrays(photo, mask, mirror_reflection(photo, mask)), None))
    return out


def param_error(est: Params, truth: Params) -> dict:
    err = {}
    for n in GEOMETRY_NAMES:
        s = SPEC_BY_NAME[n]
        d = abs(getattr(est, n) - getattr(truth, n))
        if n == "winddir":  # the spectrum's direction is 180-periodic in its cos^2 spreading: report both
            d = min(d, 180 - d)
        err[n] = round(d / (s.hi - s.lo), 4)
    err["mean"] = round(float(np.mean([err[n] for n in GEOMETRY_NAMES])), 4)
    return err


#: the fairness bound on parameter recovery (synthetic scenes): median over seeds of the mean
#: unit-coordinate error of the 7 geometry numbers
PARAM_ERROR_BOUND = 0.10


def start_params() -> Params:
    """START: every method's first point. 0.42 of the search box (unit coordinates; off-centre so that no
    coordinate is a synthetic truth: the centre has syn-rough-low's winddir, 0.45 syn-calm-high's angle) for the geometry,
    Params()'s colours: not the truth of any synthetic scene (Params() itself is syn-moderate's
    height and fov)."""
    from stillwave.params import PARAM_NAMES

    u = Params().to_unit()
    for i, n in enumerate(PARAM_NAMES):
        if n in GEOMETRY_NAMES:
            u[i] = 0.42
    return Params.from_unit(u)


#: the code the references depend on (paths under src/stillwave)
REFERENCE_CODE = ("render", "fit/energy.py", "fit/detail.py", "fit/finedetail.py", "fit/variants.py", "fit/dists.py",
                  "fit/histogram.py", "fit/colors.py", "fit/search.py",
                  "fit/optimizers.py", "fit/cuckoo.py", "params.py")


def reference_key(images, backbone, extra: str = "") -> str:
    """sha256 over the reference's code (REFERENCE_CODE's .py files), the DISTS weights file and
    the scene's images: a reference computed under another key is stale."""
    import hashlib

    from stillwave.provenance import sha256_file

    src = REPO / "src" / "stillwave"
    h = hashlib.sha256()
    for rel in REFERENCE_CODE:
        q = src / rel
        for f in sorted(q.rglob("*.py")) if q.is_dir() else [q]:
            h.update(f"{f.relative_to(src)}:{sha256_file(f)}\n".encode())
    w = Path(getattr(backbone, "source", "") or "")
    h.update(f"backbone:{backbone.name}:{sha256_file(w) if w.is_file() else w}\n".encode())
    for a in (images.photo, images.mask, images.reflection):
        h.update(hashlib.sha256(np.ascontiguousarray(a).tobytes()).digest())
    h.update(extra.encode())
    return h.hexdigest()


def truth_energy(full, truth: Params) -> dict:
    """The truth scored as the candidates are (its colours solved), and with its own colours."""
    fr, solved = full.render_solved([truth])
    t = full.score(fr, full.fine_grads(solved))
    own = full([truth])
    return {"energy_true_params": float(t.energy[0]), "energy_true_params_terms": [float(t.dists[0]), float(t.hist[0])],
            "energy_true_params_own_colors": float(own.energy[0])}


def _spread(vals) -> dict:
    v = [float(x) for x in vals]
    return {"median": float(np.median(v)), "min": min(v), "max": max(v), "n": len(v)}


#: FitSettings fields set from the command line (--camera-prior): every fit of stage_fit uses them
FIT_OVERRIDES: dict = {}


def _save(stage: str, obj: dict) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS / f".fit_{stage}.json.tmp"
    tmp.write_text(json.dumps(obj, indent=1) + "\n")
    os.replace(tmp, RESULTS / f"fit_{stage}.json")


def _load(stage: str) -> dict:
    f = RESULTS / f"fit_{stage}.json"
    return json.loads(f.read_text()) if f.is_file() else {}


# --- stage: energy variants --------------------------------------------------------------
def stage_variants(scenes, backbone, n_cand: int, n_speed: int) -> dict:
    from scipy.stats import spearmanr

    from stillwave.fit.energy import VARIANTS, Energy
    from stillwave.fit.search import GeometryProblem

    import torch

    torch.set_num_threads(1)
    res = {"evals_per_s": {}, "spearman": {}, "torch_threads": 1, "load_avg": os.getloadavg()}
    name0, im0, _ = scenes[0]
    rng = np.random.default_rng(0)
    ps = [Params().replace(**{n: SPEC_BY_NAME[n].lo + rng.random() * (SPEC_BY_NAME[n].hi - SPEC_BY_NAME[n].lo)
                              for n in GEOMETRY_NAMES}) for _ in range(n_speed)]
    for v in VARIANTS:
        e = Energy(im0, v, backbone=backbone)
        e.render_solved(ps[:2])
        walls, cpus, givens = [], [], []
        for _ in range(3):  # 3 runs: the median and the spread
            t = time.perf_counter()
            c = time.process_time()
            fr, _ = e.render_solved(ps)
            e.score(fr)
            walls.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
            t = time.perf_counter()
            e.score(e.render(ps))
            givens.append(time.perf_counter() - t)
        wall, cpu, wall_given = float(np.median(walls)), float(np.median(cpus)), float(np.median(givens))
        res["evals_per_s"][v] = {"solved_colors": round(n_speed / wall, 2), "given_colors": round(n_speed / wall_given, 2),
                                 "cpu_ms_per_eval": round(1000 * cpu / n_speed, 1), "scene": name0,
                                 "solved_colors_spread": _spread([n_speed / w for w in walls]),
                                 "given_colors_spread": _spread([n_speed / w for w in givens]), "runs": 3,
                                 "load_avg_1min": os.getloadavg()[0]}
        print(f"[variants] {v}: {res['evals_per_s'][v]}", file=sys.stderr, flush=True)
    for name, im, truth in scenes:
        center = truth if truth is not None else Params()
        prob = GeometryProblem(Energy(im, "cheap", backbone=backbone), center)
        cu = prob.to_unit(center)
        x = np.concatenate([rng.random((n_cand // 2, prob.dim)),
                            np.clip(cu + 0.08 * rng.standard_normal((n_cand - n_cand // 2, prob.dim)), 0, 1)])
        geoms = [prob.to_params(xi) for xi in x]
        energies = {}
        for v in VARIANTS:
            e = Energy(im, v, backbone=backbone)
            vals = []
            for i in range(0, len(geoms), 8):
                fr, _ = e.render_solved(geoms[i : i + 8])
                vals.append(e.score(fr).energy)
            energies[v] = np.concatenate(vals)
            print(f"[variants] {name} {v} done", file=sys.stderr, flush=True)
        res["spearman"][name] = {v: round(float(spearmanr(energies[v], energies["full"]).statistic), 4)
                                 for v in VARIANTS if v != "full"}
        # ranking among the better half (what matters late in a search)
        good = energies["full"] <= np.median(energies["full"])
        res["spearman"][name + ":best-half"] = {v: round(float(spearmanr(energies[v][good], energies["full"][good]).statistic), 4)
                                                for v in VARIANTS if v != "full"}
        res["spearman"][name + ":n"] = len(geoms)
        print(f"[variants] {name}: {res['spearman'][name]}", file=sys.stderr, flush=True)
        _save("variants", res)
    return res


# --- stage: optimisers at equal budgets ---------------------------------------------------
def _curve(history) -> list:
    return [[h.evals, round(h.seconds, 2), round(h.best, 5)] for h in history]


def stage_fit(scenes, backbone, optimizers, budget: float, only_default_on=None, seeds=(0, 1, 2)) -> dict:
    from stillwave.fit.search import DEFAULT_OPTIMIZER, estimate_params, make_energy
    from stillwave.fit.settings import FitSettings

    res = _load("fit") or {"runs": {}}
    res["budget_seconds"] = budget
    res["start"] = "start_params(): geometry at 0.42 of the search box (unit coordinates), Params()'s colours"
    res["load_avg_at_start"] = os.getloadavg()
    for name, im, truth in scenes:
        # the energies exactly as the fit builds them from its config (detail weight, fine detail, grid)
        cfg0 = FitSettings(**FIT_OVERRIDES)
        cheap = make_energy(im, cfg0.energy, cfg0, backbone)
        full = make_energy(im, "full", cfg0, backbone)
        refine = make_energy(im, cfg0.refine, cfg0, backbone) if cfg0.refine else None
        key = reference_key(im, backbone)
        entry = res["runs"].setdefault(name, {})
        if entry.get("reference_key") != key:  # code, weights or scene changed: nothing old is comparable
            entry.clear()
            entry["reference_key"] = key
        entry.update(_scene_source(name))
        if truth is not None and "energy_true_params" not in entry:
            entry.update(truth_energy(full, truth))
        start = start_params()
        if truth is not None:
            entry["param_error_start"] = param_error(start, truth)
        entry["energy_start"] = float(full([start]).energy[0])
        # warm-up: numba compiles (or loads) its kernels once per process, oneDNN makes its primitives
        for e in (cheap, refine):
            if e is not None:
                e([start] * 4, solve=True)
        for opt in optimizers:
            if only_default_on is not None and name not in only_default_on and opt != DEFAULT_OPTIMIZER:
                continue
            runs = []
            for seed in seeds:
                t0 = time.perf_counter()
                c0 = time.process_time()
                load0 = os.getloadavg()[0]
                r = estimate_params(im, FitSettings(optimizer=opt, budget_seconds=budget, seed=seed, **FIT_OVERRIDES), start=start,
                                    backbone=backbone, energies=(cheap, full, refine), t_start=t0)
                run = {"seed": seed, "energy": r.energy, "dists": r.dists, "hist": r.hist, "search_energy": r.search_energy,
                       "refine_energy": r.refine_energy, "evals": r.evals, "refine_evals": r.refine_evals,
                       "seconds": round(r.seconds, 2), "cpu_seconds": round(time.process_time() - c0, 2),
                       "measured_at": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                       "load_avg_1min": [load0, os.getloadavg()[0]], "water_coverage": round(full.coverage(r.params), 4),
                       "params": r.params.to_dict(), "curve": _curve(r.history)}
                if truth is not None:
                    run["param_error"] = param_error(r.params, truth)
                runs.append(run)
                print(f"[fit] {name} {opt} seed {seed}: energy {r.energy:.4f} (search {r.search_energy:.4f}) {r.evals} evals "
                      f"{r.seconds:.1f} s" + (f" true {entry['energy_true_params']:.4f} err {run['param_error']['mean']}" if truth else ""),
                      file=sys.stderr, flush=True)
            entry[opt] = {"seeds": runs, "energy": _spread([r["energy"] for r in runs])["median"],
                          "energy_spread": _spread([r["energy"] for r in runs]),
                          "search_energy_spread": _spread([r["search_energy"] for r in runs]),
                          "evals": int(np.median([r["evals"] for r in runs]))}
            if truth is not None:
                entry[opt]["param_error"] = {n: _spread([r["param_error"][n] for r in runs])["median"] for n in runs[0]["param_error"]}
                entry[opt]["param_error_spread"] = {n: _spread([r["param_error"][n] for r in runs]) for n in runs[0]["param_error"]}
            _save("fit", res)
    return res


def _scene_source(name: str) -> dict:
    if name.startswith("real-"):
        return {"scene_source": "../shared/photos/" + name[len("real-"):] + ".* with its hand mask (bench/segment_masks.json), "
                                "at most 640 px wide",
                "reflect_stage": "not run: the reflection texture is the photo mirrored at the shoreline (mirror_reflection)"}
    return {"scene_source": "synthetic: rendered by stillwave from known parameters (SYNTHETIC), waves of another seed and time",
            "reflect_stage": "not run: the synthetic scene's own reflection texture"}


# --- stage: the paper's cuckoo search to 19,000 evaluations --------------------------------
def stage_cuckoo(scenes, backbone, evals: int, max_seconds: float, variant: str, optimizer: str) -> dict:
    from stillwave.fit.energy import Energy
    from stillwave.fit.search import estimate_params
    from stillwave.fit.settings import FitSettings

    for name, im, truth in scenes:
        res = {"runs": {}}
        res.update(evals_target=evals, variant=variant, optimizer=optimizer, colors="search (all 22 numbers, as the paper)",
                   termination="none (run to the evaluation target)")
        cheap = Energy(im, variant, backbone=backbone)
        full = Energy(im, "full", backbone=backbone)
        cheap([start_params()])  # warm-up (numba)
        t0 = time.perf_counter()
        r = estimate_params(im, FitSettings(optimizer=optimizer, budget_seconds=max_seconds, max_evals=evals, seed=0,
                                          colors="search", energy=variant,
                                          optimizer_options={"termination": "none"}), start=start_params(),
                            backbone=backbone, energies=(cheap, full), t_start=t0)
        run = {"reference_key": reference_key(im, backbone), "start": "start_params()",
               "energy": r.energy, "search_energy": r.search_energy, "evals": r.evals, "seconds": round(r.seconds, 1),
               "iterations": len(r.history), "terminated": r.terminated, "reached_target": r.evals >= evals,
               "params": r.params.to_dict(), "curve": _curve(r.history)[:: max(1, len(r.history) // 200)]}
        if truth is not None:
            run["param_error"] = param_error(r.params, truth)
        res["runs"][name] = run
        print(f"[cuckoo] {name}: energy {r.energy:.4f} after {r.evals} evals, {r.seconds:.0f} s", file=sys.stderr, flush=True)
        _save(f"cuckoo-{name}", res)
    return res


def _load_cuckoo() -> dict:
    runs = {}
    for f in sorted(RESULTS.glob("fit_cuckoo-*.json")):
        runs.update(json.loads(f.read_text()).get("runs", {}))
    return {"runs": runs}


# --- report -------------------------------------------------------------------------------
def rescore_cuckoo(backbone) -> None:
    """Check the cuckoo references' keys against the current code and data. A stale run (its
    search ran under other code) is marked stale: the summary leaves it out of the comparison
    until ``--stage cuckoo`` reruns it. Current runs get their parameters' energies on ``cheap``
    (what the cuckoo search optimised) and ``full``, with this process's code."""
    from stillwave.fit.energy import Energy

    files = sorted(RESULTS.glob("fit_cuckoo-*.json"))
    if not files:
        return
    scenes = {n: im for n, im, _ in synthetic_scenes() + real_scenes()}
    for f in files:
        c = json.loads(f.read_text())
        for name, run in c.get("runs", {}).items():
            if name not in scenes:
                continue
            key = reference_key(scenes[name], backbone)
            run["stale"] = run.get("reference_key") != key
            if run["stale"]:
                print(f"[cuckoo] {name}: stale reference (code, weights or scene changed): rerun --stage cuckoo",
                      file=sys.stderr, flush=True)
                continue
            p = Params.from_dict(run["params"])
            run["energy_full"] = float(Energy(scenes[name], "full", backbone=backbone)([p]).energy[0])
            run["energy_cheap"] = float(Energy(scenes[name], "cheap", backbone=backbone)([p]).energy[0])
        _save(f.stem[len("fit_"):], c)


def report() -> dict:
    from stillwave.fit.search import DEFAULT_OPTIMIZER

    v, f, c = _load("variants"), _load("fit"), _load_cuckoo()
    out = {"bench": "fit", "default_optimizer": DEFAULT_OPTIMIZER, "machine": machine(),
           "evals_per_s": {k: x["solved_colors"] for k, x in v.get("evals_per_s", {}).items()},
           "evals_per_s_detail": v.get("evals_per_s", {}),
           "spearman_vs_full": v.get("spearman", {}), "budget_seconds": f.get("budget_seconds"),
           "start": f.get("start"), "param_error_bound": PARAM_ERROR_BOUND, "scenes": {}}
    optimizers = set()
    for name, e in f.get("runs", {}).items():
        s = {k: e[k] for k in ("scene_source", "reflect_stage") if k in e}
        d = e.get(DEFAULT_OPTIMIZER)
        if isinstance(d, dict) and "energy_spread" in d:
            s["energy_default"] = round(d["energy"], 5)
            s["energy_default_spread"] = d["energy_spread"]
            s["search_energy_default_spread"] = d["search_energy_spread"]
            s["evals_default"] = d["evals"]
            if "param_error" in d:
                s["param_error_default"] = d["param_error"]
                s["param_error_default_spread"] = d["param_error_spread"]
                s["param_error_within_bound"] = d["param_error"]["mean"] <= PARAM_ERROR_BOUND
        if "param_error_start" in e:
            s["param_error_start"] = e["param_error_start"]
        if "energy_true_params" in e:
            s["energy_true_params"] = round(e["energy_true_params"], 5)
            s["energy_true_params_own_colors"] = round(e.get("energy_true_params_own_colors", float("nan")), 5)
            if "energy_default" in s:
                s["ratio_default_to_true"] = round(s["energy_default"] / s["energy_true_params"], 4)
        for opt, run in e.items():
            if isinstance(run, dict) and "energy_spread" in run:
                optimizers.add(opt)
                s.setdefault("energy_by_optimizer", {})[opt] = run["energy_spread"]
                if "param_error" in run:
                    s.setdefault("param_error_mean_by_optimizer", {})[opt] = run["param_error"]["mean"]
        cr = c.get("runs", {}).get(name)
        if cr and cr.get("reference_key") == e.get("reference_key") and not cr.get("stale", True):
            s["cuckoo_19k_evals"] = cr["evals"]
            s["cuckoo_19k_seconds"] = cr["seconds"]
            s["energy_cuckoo_19k_cheap"] = round(cr.get("energy_cheap", cr["search_energy"]), 5)
            s["energy_cuckoo_19k_full"] = round(cr.get("energy_full", cr["energy"]), 5)
            if isinstance(d, dict) and "search_energy_spread" in d:
                # judged on what both optimised: the cheap energy of their search's result
                s["default_beats_cuckoo_19k"] = d["search_energy_spread"]["median"] <= s["energy_cuckoo_19k_cheap"]
                s["default_beats_cuckoo_19k_all_seeds"] = d["search_energy_spread"]["max"] <= s["energy_cuckoo_19k_cheap"]
            s["cuckoo_full_note"] = ("on full the default had a full-bf16 refinement, the cuckoo search none: "
                                     "energy_default vs energy_cuckoo_19k_full is not like for like")
        elif cr:
            s["cuckoo_19k_reference"] = "stale (other code, weights or scene): left out; rerun --stage cuckoo"
        out["scenes"][name] = s
    syn = [s for k, s in out["scenes"].items() if "ratio_default_to_true" in s]
    out["synthetic_target_met"] = f"{sum(s['ratio_default_to_true'] <= 1.02 for s in syn)}/{len(syn)}"
    pe = [s for s in out["scenes"].values() if "param_error_within_bound" in s]
    out["param_error_target_met"] = f"{sum(s['param_error_within_bound'] for s in pe)}/{len(pe)}"
    real = [s for k, s in out["scenes"].items() if "default_beats_cuckoo_19k" in s]
    out["cuckoo_target_met"] = f"{sum(s['default_beats_cuckoo_19k'] for s in real)}/{len(real)}"
    ranks = {o: [] for o in optimizers}
    for s in out["scenes"].values():
        d = {o: x["median"] for o, x in s.get("energy_by_optimizer", {}).items()}
        if set(d) == optimizers and len(d) > 1:
            for r, o in enumerate(sorted(d, key=d.get)):
                ranks[o].append(r + 1)
    out["mean_rank"] = {o: round(float(np.mean(r)), 2) for o, r in ranks.items() if r}
    out["load_avg_at_end"] = os.getloadavg()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stage", choices=("all", "variants", "fit", "default", "cuckoo", "rescore", "report"), default="all")
    ap.add_argument("--budget", type=float, default=60.0, help="seconds per fit (default 60)")
    ap.add_argument("--optimizers", default="cmaes,de,cuckoo")
    ap.add_argument("--compare-on", default=None, help="comma list of scenes where all optimisers run (default: all)")
    ap.add_argument("--scenes", default=None, help="comma list of scene names (default: all)")
    ap.add_argument("--candidates", type=int, default=100, help="candidates per scene for the Spearman check")
    ap.add_argument("--spearman-scenes", default="syn-moderate,syn-rough-high,real-plasma-summer_1am")
    ap.add_argument("--cuckoo-evals", type=int, default=19000)
    ap.add_argument("--cuckoo-max-seconds", type=float, default=3600.0)
    ap.add_argument("--cuckoo-variant", default="cheap")
    ap.add_argument("--cuckoo-scenes", default=None, help="default: the real photos")
    ap.add_argument("--seeds", default="0,1,2", help="seeds of each (scene, optimiser) fit (at least 3 for a figure)")
    ap.add_argument("--quick", action="store_true", help="short run to check the plumbing (10 s fits, 2 scenes, 3 seeds)")
    ap.add_argument("--camera-prior", type=float, default=None,
                    help="weight of the fit's camera prior (default: FitSettings's; 0: off)")
    ap.add_argument("--results-tag", default="", help="write the results under bench/results/TAG/ (a variant's own folder)")
    args = ap.parse_args()
    if args.camera_prior is not None:
        FIT_OVERRIDES["camera_prior"] = args.camera_prior
    if args.results_tag:
        global RESULTS
        RESULTS = RESULTS / args.results_tag

    from stillwave.fit.dists import load_backbone

    backbone = load_backbone()
    print(f"[bench] DISTS backbone: {backbone.metric_name}", file=sys.stderr, flush=True)
    seeds = tuple(int(x) for x in args.seeds.split(","))
    if args.quick:  # its own results folder: a plumbing run never mixes with the real one
        RESULTS = RESULTS / "quick"
        args.budget, args.candidates, args.cuckoo_evals = 10.0, 8, 200
    if args.stage not in ("report", "rescore"):
        scenes = synthetic_scenes() + real_scenes()
        if args.scenes:
            keep = args.scenes.split(",")
            scenes = [s for s in scenes if s[0] in keep]
        if args.quick:
            scenes = scenes[:1] + [s for s in scenes if s[0].startswith("real")][:1]
    if args.stage in ("all", "variants"):
        sp = args.spearman_scenes.split(",")
        sel = [s for s in scenes if s[0] in sp] or scenes[:2]
        stage_variants(sel, backbone, args.candidates, 8 if args.quick else 16)
    if args.stage in ("all", "fit"):
        stage_fit(scenes, backbone, args.optimizers.split(","), args.budget,
                  only_default_on=None if not args.compare_on else args.compare_on.split(","), seeds=seeds)
    if args.stage == "default":
        from stillwave.fit.search import DEFAULT_OPTIMIZER

        stage_fit(scenes, backbone, [DEFAULT_OPTIMIZER], args.budget, seeds=seeds)
    if args.stage in ("all", "cuckoo"):
        want = args.cuckoo_scenes.split(",") if args.cuckoo_scenes else None
        sel = [s for s in scenes if (s[0] in want if want else s[2] is None)]
        stage_cuckoo(sel, backbone, args.cuckoo_evals, args.cuckoo_max_seconds, args.cuckoo_variant, "cuckoo")
    if args.stage in ("all", "rescore"):
        rescore_cuckoo(backbone)
    out = report()
    RESULTS.mkdir(parents=True, exist_ok=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "fit.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
