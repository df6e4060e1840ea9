"""`stillwave fit DIR` and `stillwave energy DIR`: the parameter search (paper §4) as commands."""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import InputError
from ..params import load_params_file
from .optimizers import OPTIMIZERS
from .variants import DETAIL_WEIGHT, FINE_SHARE, VARIANTS
from .priors import CAMERA_PRIOR_WEIGHT

__all__ = ["register", "run_fit", "run_energy"]


def register(sub) -> None:
    from .optimizers import DEFAULT_OPTIMIZER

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
    p.add_argument("--ranges", choices=("full", "authors"), default="full",
                   help="box the search explores for the camera: full (the parameters' own ranges, default) or authors "
                        "(the span of the authors' 26 published sets: height 15-75 m, angle 65-105, fov 45-70)")
    p.add_argument("--horizon-prior", type=float, default=0.0, metavar="W",
                   help="weight of the horizon prior for open water (water across the frame under a straight, level "
                        "edge: the camera's horizon just above it); default 0: off")
    p.add_argument("--grid", type=int, default=None, help="FFT grid of every energy of the fit (default: the energies' 128)")
    p.add_argument("--detail-weight", type=float, default=DETAIL_WEIGHT,
                   help=f"weight of the energy's detail term (default {DETAIL_WEIGHT}; 0: the paper's energy)")
    p.add_argument("--fine-share", type=float, default=FINE_SHARE, metavar="S",
                   help=f"share of the detail term measured where the water is shown: small windows of the water at the "
                        f"photo's resolution with the video's 512 FFT grid (default {FINE_SHARE:g}); the rest on the "
                        f"search's small crop (0: all of it)")
    p.add_argument("--camera-prior", type=float, default=0.0, metavar="W",
                   help=f"weight of the soft camera prior (default 0: off; {CAMERA_PRIOR_WEIGHT} was measured): vertical fov of "
                        "ordinary lenses (40-60 deg landscape, 40-70 portrait, or the EXIF lens's +-5), height 15-75 "
                        "and pitch 65-105 as in the paper's published sets; quadratic outside")
    p.add_argument("--no-exif", action="store_true", help="ignore the photo's EXIF focal length in the camera prior")
    p.add_argument("--final-views", type=int, default=1, metavar="N",
                   help="the final decision averages the full energy over N times of the wave loop (default 1)")
    p.add_argument("--final-grid", type=int, default=None, metavar="N",
                   help="FFT grid of the final decision (default: the fit's; 512: the video's, the sea shown)")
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
    e.add_argument("--detail-weight", type=float, default=DETAIL_WEIGHT,
                   help=f"weight of the detail term (default {DETAIL_WEIGHT}; 0: the paper's energy)")
    e.add_argument("--fine-share", type=float, default=FINE_SHARE, metavar="S",
                   help=f"share of the detail term measured in windows at the photo's resolution (default {FINE_SHARE:g}, "
                        f"as the fit)")
    e.add_argument("--backbone", choices=("auto", "imagenet", "hed"), default="auto")
    e.add_argument("--vgg16", metavar="PTH", default=None)
    e.set_defaults(func=run_energy)


def _backbone(args):
    from .dists import load_backbone

    return load_backbone(args.backbone, vgg16_path=args.vgg16)


def run_energy(args: argparse.Namespace) -> int:
    from ..scene import Scene
    from .energy import Energy
    from .stage import scene_images

    scene = Scene.open(args.dir)
    images = scene_images(scene)
    if args.params:
        params = load_params_file(args.params)[0]
        source = args.params
    else:
        ps = scene.params()
        if not ps:
            raise InputError(f"scene {scene.root} has no parameters yet: run `stillwave fit {scene.root}` or pass --params")
        params, source = ps[0], "scene"
    variant = args.energy or ("full" if args.full else "cheap")
    en = Energy(images, variant, backbone=_backbone(args), detail=args.detail_weight, fine_share=args.fine_share)
    t = en([params])
    out = {
        "energy": float(t.energy[0]),
        "dists": float(t.dists[0]),
        "hist": float(t.hist[0]),
        "detail": float(t.detail[0]),
        "lambda": en.lam,
        "detail_weight": en.detail_weight,
        "fine_share": en.fine_share if en.fine is not None else 0.0,
        "variant": variant,
        "metric": en.metric_name,
        "backbone": en.backbone.name,
        "params": source,
    }
    print(json.dumps(out))
    return 0


def _is_cli_process() -> bool:
    """True when this process is the `stillwave` command (``python -m stillwave`` or the console
    script), not a program that calls the CLI's ``main`` (a test runner, a notebook), whose age says
    nothing about this fit."""
    from pathlib import Path

    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if getattr(spec, "name", None) in ("stillwave.__main__", "stillwave"):
        return True
    return Path(sys.argv[0] if sys.argv else "").name == "stillwave"


def run_fit(args: argparse.Namespace) -> int:
    import time

    from .stage import FitInterrupted, FitSettings, fit_scene, process_age

    # the budget covers the interpreter's start and imports when the fit is what this process is for
    t_start = time.perf_counter() - (process_age() if _is_cli_process() else 0.0)

    settings = FitSettings(
        optimizer=args.optimizer, budget_seconds=args.budget_seconds, max_evals=args.max_evals, seed=args.seed,
        resume=args.resume, energy=args.energy, refine=None if args.refine == "none" else args.refine,
        refine_share=args.refine_share, colors=args.colors, backbone=args.backbone, vgg16=args.vgg16,
        ranges=args.ranges, horizon_prior=args.horizon_prior, grid=args.grid, detail_weight=args.detail_weight,
        fine_share=args.fine_share,
        camera_prior=args.camera_prior, exif=not args.no_exif, final_views=args.final_views, final_grid=args.final_grid,
    )
    try:
        out = fit_scene(args.dir, settings, progress=not args.quiet, t_start=t_start)
    except FitInterrupted as e:
        print(f"stillwave fit: {e}", file=sys.stderr)
        return 130
    print(json.dumps(out.summary()))
    return 0
