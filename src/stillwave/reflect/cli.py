"""`stillwave reflect DIR`: the scene's reflection texture (paper §3) -> DIR/reflection.png."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..errors import InputError

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    from .infer import InferSettings

    p = subparsers.add_parser(
        "reflect",
        help="predict the reflection texture of a scene (writes reflection.png)",
        description=(
            "Predict the reflection texture (what the water reflects, as if it were a flat mirror, "
            "dilated beyond the water) from the scene's photo and water mask: 224x224 patches with "
            "80% overlap, Gaussian-weighted stitching, Telea inpainting of the non-water region."
        ),
    )
    p.add_argument("scene", type=Path, metavar="DIR", help="scene folder with a photo and mask.png")
    p.add_argument(
        "--work-size",
        type=int,
        default=InferSettings.work_size,
        help=f"longest side in pixels at which patches are predicted (default {InferSettings.work_size}; 0 = full resolution, much slower)",
    )
    p.add_argument("--weights", type=Path, default=None, help="other network weights (safetensors with a JSON beside it)")
    p.add_argument("--no-check", action="store_true", help="accept weights without a sha256 JSON")
    p.add_argument("--threads", type=int, default=0, help="torch threads (0 = torch's default)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import torch

    from ..scene import Scene
    from .build import load_net
    from .infer import InferSettings, predict_reflection

    if args.work_size < 0 or (0 < args.work_size < 224):
        raise InputError(f"--work-size must be 0 or at least 224, got {args.work_size}")
    if args.threads < 0:
        raise InputError(f"--threads must be 0 or positive, got {args.threads}")
    if args.threads:
        torch.set_num_threads(args.threads)
    scene = Scene.open(args.scene)
    photo = scene.photo()
    mask = scene.mask()
    net = load_net(args.weights, check_sha256=not args.no_check)
    t0 = time.perf_counter()
    tex = predict_reflection(photo, mask, net, InferSettings(work_size=args.work_size))
    dt = time.perf_counter() - t0
    scene.set_reflection(tex, source="network")
    scene.record(
        "reflection",
        source="network",
        weights=str(args.weights or "bundled"),
        work_size=args.work_size,
        seconds=round(dt, 2),
    )
    scene.save()
    h, w = tex.shape[:2]
    print(f"wrote {scene.root / 'reflection.png'} ({w}x{h}, {dt:.1f} s)")
    return 0
