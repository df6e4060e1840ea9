"""`stillwave fit DIR` and `stillwave energy DIR`: the parameter search (paper §4) as commands."""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import InputError
from ..fit.settings import FitSettings
from ..options import add_options, from_args
from ..params import load_params_file

__all__ = ["register", "run_fit", "run_energy"]

#: The settings the `energy` command shares with the fit (it scores as the fit's search does).
ENERGY_OPTIONS = ("energy", "detail_weight", "fine_share", "backbone", "vgg16")
#: {subcommand: (the settings classes whose fields are its options (a class, or a class and the
#: names of the fields it uses), its other arguments: which scene and parameters, how verbose)}
OPTIONS = {"fit": ((FitSettings,), ("dir", "quiet")),
           "energy": (((FitSettings, ENERGY_OPTIONS),), ("dir", "params", "full"))}


def register(sub) -> None:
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
    add_options(p, FitSettings)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_fit)

    e = sub.add_parser(
        "energy",
        help="print the energy of a parameter set (paper §4.1) as one JSON line",
        description="Energy = DISTS + HSV-histogram Hellinger (+ the detail term) on the water, as the fit sees it.",
    )
    e.add_argument("dir", metavar="DIR", help="scene folder")
    e.add_argument("--params", metavar="P.json", default=None, help="parameter file (ours or the demo's); default: the scene's")
    e.add_argument("--full", action="store_true", help="the full energy (256 px, all of DISTS) instead of the search's cheap one")
    add_options(e, FitSettings, only=ENERGY_OPTIONS, defaults={"energy": None}, show_experimental=True)
    e.set_defaults(func=run_energy)


def _backbone(settings: FitSettings):
    from ..fit.dists import load_backbone

    return load_backbone(settings.backbone, vgg16_path=settings.vgg16)


def run_energy(args: argparse.Namespace) -> int:
    from ..fit.energy import Energy
    from ..fit.stage import scene_images
    from ..scene import Scene

    variant = args.energy or ("full" if args.full else "cheap")
    settings = from_args(FitSettings, args, energy=variant)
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
    en = Energy(images, variant, backbone=_backbone(settings), detail=settings.detail_weight,
                fine_share=settings.fine_share)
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

    from ..fit.stage import FitInterrupted, fit_scene, process_age

    # the budget covers the interpreter's start and imports when the fit is what this process is for
    t_start = time.perf_counter() - (process_age() if _is_cli_process() else 0.0)

    settings = from_args(FitSettings, args)
    try:
        out = fit_scene(args.dir, settings, progress=not args.quiet, t_start=t_start)
    except FitInterrupted as e:
        print(f"stillwave fit: {e}", file=sys.stderr)
        return 130
    print(json.dumps(out.summary()))
    return 0
