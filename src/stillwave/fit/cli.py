"""`stillwave fit DIR` and `stillwave energy DIR`: the parameter search (paper §4) as commands."""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import InputError, StillwaveError
from ..params import Params, load_params_file
from .optimizers import OPTIMIZERS
from .energy import VARIANTS

__all__ = ["register", "run_fit", "run_energy"]

STATE_FILE = "fit_state.json"
LOG_FILE = "fit.jsonl"


def register(sub) -> None:
    from .search import DEFAULT_OPTIMIZER

    p = sub.add_parser(
        "fit",
        help="estimate the render parameters from the photo (paper §4)",
        description=(
            "Search the wind, waves, camera, water colour and light that make the renderer reproduce the photo's "
            "water. Writes the best parameters into the scene, fit.jsonl, fit.png and best.png. Ctrl-C keeps the "
            "best so far; --resume continues from it."
        ),
    )
    p.add_argument("dir", metavar="DIR", help="scene folder (with mask and reflection texture)")
    p.add_argument("--optimizer", choices=sorted(OPTIMIZERS), default=DEFAULT_OPTIMIZER,
                   help=f"search algorithm (default {DEFAULT_OPTIMIZER}, chosen by bench/fit.py; 'cuckoo' is the paper's)")
    p.add_argument("--budget-seconds", type=float, default=60.0, help="wall-clock budget, final rescoring included (default 60)")
    p.add_argument("--max-evals", type=int, default=None, help="also stop after this many evaluations")
    p.add_argument("--seed", type=int, default=0, help="seed of the search (default 0)")
    p.add_argument("--resume", action="store_true", help="continue from the best of an earlier, interrupted fit")
    p.add_argument("--energy", choices=sorted(VARIANTS), default="cheap", help="energy variant of the search (default cheap)")
    p.add_argument("--refine", choices=sorted(VARIANTS) + ["none"], default="full-bf16",
                   help="energy of the refinement that ends the search (default full-bf16; none: no refinement; "
                        "the paper's cuckoo search never refines)")
    p.add_argument("--refine-share", type=float, default=0.3, help="share of the search's time for the refinement (default 0.3)")
    p.add_argument("--colors", choices=("solve", "search"), default="solve",
                   help="solve the 15 colour numbers by least squares (default) or search them like the paper")
    p.add_argument("--backbone", choices=("auto", "imagenet", "hed"), default="auto",
                   help="VGG16 weights for DISTS: auto uses a local ImageNet VGG16 if present, else HED's")
    p.add_argument("--vgg16", metavar="PTH", default=None, help="torchvision vgg16-397923af.pth to use (true DISTS)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_fit)

    e = sub.add_parser(
        "energy",
        help="print the energy of a parameter set (paper §4.1) as one JSON line",
        description="Energy = DISTS + HSV-histogram Hellinger on the water's bounding box, as the search sees it.",
    )
    e.add_argument("dir", metavar="DIR", help="scene folder")
    e.add_argument("--params", metavar="P.json", default=None, help="parameter file (ours or the demo's); default: the scene's")
    e.add_argument("--full", action="store_true", help="the full energy (256 px, all of DISTS) instead of the search's cheap one")
    e.add_argument("--energy", choices=sorted(VARIANTS), default=None, help="any energy variant by name")
    e.add_argument("--backbone", choices=("auto", "imagenet", "hed"), default="auto")
    e.add_argument("--vgg16", metavar="PTH", default=None)
    e.set_defaults(func=run_energy)


def _scene_images(d: str):
    from ..render import SceneImages
    from ..scene import Scene

    scene = Scene.open(d)
    return scene, SceneImages.from_arrays(scene.photo(), scene.mask(), scene.reflection())


def _backbone(args):
    from .dists import load_backbone

    return load_backbone(args.backbone, vgg16_path=args.vgg16)


def run_energy(args: argparse.Namespace) -> int:
    from .energy import Energy

    scene, images = _scene_images(args.dir)
    if args.params:
        params = load_params_file(args.params)[0]
        source = args.params
    else:
        ps = scene.params()
        if not ps:
            raise InputError(f"scene {scene.root} has no parameters yet: run `stillwave fit {scene.root}` or pass --params")
        params, source = ps[0], "scene"
    variant = args.energy or ("full" if args.full else "cheap")
    en = Energy(images, variant, backbone=_backbone(args))
    t = en([params])
    out = {
        "energy": float(t.energy[0]),
        "dists": float(t.dists[0]),
        "hist": float(t.hist[0]),
        "lambda": en.lam,
        "variant": variant,
        "metric": en.metric_name,
        "backbone": en.backbone.name,
        "params": source,
    }
    print(json.dumps(out))
    return 0


class _Log:
    """fit.jsonl: one JSON line per iteration, each written with one write() call."""

    def __init__(self, path: Path, append: bool):
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | (os.O_APPEND if append else os.O_TRUNC), 0o644)

    def write(self, obj: dict) -> None:
        os.write(self.fd, (json.dumps(obj) + "\n").encode())

    def close(self) -> None:
        os.close(self.fd)


def read_log(path: Path) -> list[dict]:
    out = []
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                break  # a line cut by a kill: everything before it is good
    return out


def _sigterm(signum, frame):  # pragma: no cover - exercised by the kill test in a subprocess
    raise KeyboardInterrupt


def run_fit(args: argparse.Namespace) -> int:
    from ..io import atomic_write_text
    from ..params import params_to_json
    from .search import FitConfig, estimate_params
    from .energy import Energy
    from .report import save_best_png, save_fit_png

    t_start = time.perf_counter()
    scene, images = _scene_images(args.dir)
    if args.budget_seconds is not None and args.budget_seconds <= 0:
        raise InputError("--budget-seconds must be positive")
    root = scene.root
    state_path = root / STATE_FILE
    start = (scene.params() or [Params()])[0]
    extra: list[Params] = []
    evals0, secs0 = 0, 0.0
    if args.resume:
        if not state_path.is_file():
            raise InputError(f"nothing to resume in {root}: no {STATE_FILE} (run `stillwave fit {root}` first)")
        try:
            st = json.loads(state_path.read_text(encoding="utf-8"))
            best = Params.from_dict(st["best"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
            raise InputError(f"{state_path} is damaged ({e}); run without --resume") from None
        start, evals0, secs0 = best, int(st.get("evals", 0)), float(st.get("seconds", 0.0))
    config = FitConfig(optimizer=args.optimizer, budget_seconds=args.budget_seconds, max_evals=args.max_evals,
                       seed=args.seed + (evals0 if args.resume else 0), variant=args.energy, colors=args.colors,
                       refine_variant=None if args.refine == "none" else args.refine, refine_share=args.refine_share)
    backbone = _backbone(args)
    cheap = Energy(images, config.variant, backbone=backbone)
    full = Energy(images, "full", backbone=backbone)
    log = _Log(root / LOG_FILE, append=args.resume)
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=args.budget_seconds, unit="s", file=sys.stderr, dynamic_ncols=True,
                   bar_format="{desc} {bar} {n:.0f}/{total:.0f} s{postfix}", desc=f"fit ({args.optimizer})")
    best_now: dict = {"params": start, "energy": math.inf, "evals": evals0, "seconds": secs0, "variant": config.variant}
    last_save = [0.0]

    def save_state(final: bool = False) -> None:
        atomic_write_text(state_path, json.dumps({
            "best": best_now["params"].to_dict(), "energy": best_now["energy"], "variant": best_now["variant"],
            "evals": best_now["evals"], "seconds": best_now["seconds"], "optimizer": args.optimizer,
        }) + "\n")
        scene.set_params(best_now["params"], source=f"fit:{args.optimizer}" + ("" if final else " (in progress)"))
        last_save[0] = time.perf_counter()

    def on_best(p: Params, e: float) -> None:
        best_now.update(params=p, energy=e)
        if time.perf_counter() - last_save[0] > 1.0:
            save_state()

    def on_iteration(lg) -> None:
        variant = lg.extra.get("energy", config.variant)
        if variant != best_now["variant"]:  # the refinement began: its energies are on another scale
            best_now.update(variant=variant, energy=math.inf)
        best_now.update(evals=lg.evals, seconds=lg.seconds)
        log.write(lg.to_json())
        if bar is not None:
            bar.n = min(lg.seconds - secs0, bar.total or lg.seconds)
            bar.set_postfix_str(f" best {lg.best:.4f} ({lg.evals} evals)", refresh=True)

    old = signal.signal(signal.SIGTERM, _sigterm) if hasattr(signal, "SIGTERM") else None
    try:
        res = estimate_params(images, config, start=start, extra_starts=extra, backbone=backbone,
                              on_iteration=on_iteration, on_best=on_best, evals_offset=evals0, seconds_offset=secs0,
                              energies=(cheap, full), t_start=t_start)
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
        log.close()
        if bar is not None:
            bar.close()
    if res.interrupted:
        if math.isfinite(best_now["energy"]):
            save_state()
        print(f"stillwave fit: interrupted; best so far (energy {best_now['energy']:.4f}, {best_now['variant']}) "
              f"saved in {root}; continue with `stillwave fit {root} --resume`", file=sys.stderr)
        return 130
    best_now.update(params=res.params, energy=res.energy, evals=res.evals, seconds=res.seconds,
                    variant=res.final_variant or config.variant)
    save_state(final=True)
    history = read_log(root / LOG_FILE)
    save_fit_png(root / "fit.png", history, title=f"{args.optimizer}, energy {config.variant}")
    save_best_png(root / "best.png", full, res.params)
    scene.meta["fit"] = {
        "optimizer": args.optimizer,
        "energy": res.energy, "dists": res.dists, "hist": res.hist, "energy_variant": res.final_variant,
        "search_energy": res.search_energy, "search_variant": config.variant,
        "refine_energy": res.refine_energy, "refine_variant": config.refine_variant if res.refine_evals else None,
        "refine_evals": res.refine_evals,
        "metric": res.metric, "backbone": backbone.name,
        "evals": res.evals, "seconds": round(res.seconds, 2), "seed": args.seed, "colors": args.colors,
        "terminated": res.terminated, "resumed": bool(args.resume),
        "files": {"log": LOG_FILE, "plot": "fit.png", "best": "best.png"},
    }
    scene.meta.setdefault("files", {}).update({"fit_log": LOG_FILE, "fit_plot": "fit.png", "fit_best": "best.png"})
    scene.record("fit", optimizer=args.optimizer, seed=args.seed, budget_seconds=args.budget_seconds, metric=res.metric)
    scene.save()
    print(json.dumps({"energy": res.energy, "dists": res.dists, "hist": res.hist, "metric": res.metric,
                      "evals": res.evals, "seconds": round(res.seconds, 2), "optimizer": args.optimizer}))
    return 0
