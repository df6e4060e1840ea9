"""`stillwave reflect DIR`: the scene's reflection texture (paper §3) -> DIR/reflection.png."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    from .settings import InferSettings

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
    p.add_argument("--weights", type=Path, default=None, help="other network weights (safetensors with a JSON beside it); the default is the colour-normalised "
                   "network, weights/reflect_unet_colour.safetensors; the plain sRGB one it replaced is "
                   "weights/reflect_unet.safetensors")
    p.add_argument("--no-check", action="store_true", help="accept weights without a sha256 JSON")
    p.add_argument(
        "--balance",
        type=float,
        default=InferSettings.balance,
        help="plain weights only: scale the water's mean colour to this grey level before the network and "
        f"give the photo's colours back after it (default {InferSettings.balance}; 0 = off)",
    )
    p.add_argument(
        "--photo-share",
        type=float,
        default=InferSettings.photo_share,
        help="share of the texture taken from the photo itself, de-rippled by a small blur and brought to the "
        f"network's mean colour; the rest is the network's (default {InferSettings.photo_share}; 0 = the network alone, "
        "1 = the blurred photo alone)",
    )
    p.add_argument(
        "--photo-blur",
        type=float,
        default=InferSettings.photo_blur,
        help=f"the blur of that share, pixels per 1024 of the photo's height (default {InferSettings.photo_blur})",
    )
    p.add_argument(
        "--dim-channel",
        type=float,
        default=InferSettings.dim_channel,
        help="a colour channel whose mean over the water is below this fraction of the brightest one's (the red of "
        "a deep blue lake: a few levels of noise) takes its detail partly from the luminance "
        f"(e.g. 0.4; default {InferSettings.dim_channel} = off: closer to the paper's textures on a glacier lake, "
        "but paler than the photo once rendered)",
    )
    p.add_argument("--threads", type=int, default=0, help="torch threads (0 = torch's default)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .stage import ReflectSettings, reflect_scene

    out = reflect_scene(args.scene, ReflectSettings(work_size=args.work_size, weights=args.weights,
                                                    check_sha256=not args.no_check, threads=args.threads,
                                                    balance=args.balance, photo_share=args.photo_share,
                                                    photo_blur=args.photo_blur, dim_channel=args.dim_channel))
    w, h = out.size
    print(f"wrote {out.reflection} ({w}x{h}, {out.seconds:.1f} s)")
    return 0
