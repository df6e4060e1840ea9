"""`stillwave reflect DIR`: the scene's reflection texture (paper §3) -> DIR/reflection.png."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..options import add_options, from_args
from ..reflect.settings import ReflectSettings

__all__ = ["register", "run"]

#: {subcommand: (the settings classes whose fields are its options, its other arguments: which scene)}
OPTIONS = {"reflect": ((ReflectSettings,), ("scene",))}


def register(subparsers: argparse._SubParsersAction) -> None:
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
    add_options(p, ReflectSettings)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..reflect.stage import reflect_scene

    out = reflect_scene(args.scene, from_args(ReflectSettings, args))
    w, h = out.size
    print(f"wrote {out.reflection} ({w}x{h}, {out.seconds:.1f} s)")
    return 0
