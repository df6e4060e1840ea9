"""`stillwave segment PHOTO|SCENE [-o DIR] [--mask FILE] [--water X,Y] [--land X,Y] [--scribble PNG]`:
the water mask of a scene (paper §2), and a person's hints on it (segment/hints.py)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "segment",
        help="find the water in a photo (writes mask.png into the scene folder)",
        description=(
            "Segment the water of a photo with the progressive patch-based network (paper §2) "
            "and write photo, mask.png (255 = water) and scene.json into a scene folder. "
            "PHOTO may be an image file (then -o DIR is needed) or an existing scene folder."
        ),
    )
    p.add_argument("input", metavar="PHOTO|SCENE", help="a photo, or an existing scene folder")
    p.add_argument("-o", "--out", metavar="DIR", help="scene folder to write (default: the scene given as input)")
    p.add_argument("--mask", metavar="FILE", help="use this mask (white = water, photo-sized) instead of the network")
    p.add_argument("--weights", metavar="FILE", help="segmentation weights (safetensors) to use instead of the shipped ones")
    p.add_argument("--force", action="store_true", help="replace an existing scene in DIR")
    p.add_argument("--no-sheet", action="store_true", help="do not write the contact sheet mask_sheet.jpg")
    p.add_argument("--max-edge", type=int, default=2048, metavar="PX",
                   help="longest edge of the finest pyramid level (default 2048; smaller is faster)")
    p.add_argument("--batch", type=int, default=4, metavar="N", help="patches per network call (default 4)")
    p.add_argument("--min-changed", type=int, default=1, metavar="PX",
                   help="re-segment a patch only if at least PX of its pixels changed by more than 0.2 at the "
                        "previous level (default 1, the paper's rule; larger is faster)")
    p.add_argument("--water", action="append", default=[], metavar="X,Y",
                   help="hint: this pixel of the photo (x to the right, y down) is water; the mask is refined "
                        "around it (repeatable). On a scene that has a mask, that mask is refined")
    p.add_argument("--land", action="append", default=[], metavar="X,Y", help="hint: this pixel is not water (repeatable)")
    p.add_argument("--scribble", metavar="PNG",
                   help="hints painted on a photo-sized PNG: blue = water, red = land, other pixels no hint")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=run)


def _open_or_create(args):
    from ..scene import Scene, create_scene

    src = Path(args.input)
    if src.is_dir():
        if not Scene.is_scene(src):
            raise InputError(f"{src} is a folder but not a scene folder (no scene.json); pass a photo instead")
        if args.out and Path(args.out).resolve() != src.resolve():
            raise InputError("-o DIR cannot be used with a scene folder as input; the mask is written into that scene")
        return Scene.open(src)
    if not src.exists():
        raise InputError(f"photo not found: {src}")
    if not args.out:
        raise InputError("give the scene folder to write with -o DIR")
    return create_scene(src, args.out, force=args.force)


def run(args: argparse.Namespace) -> int:
    from .stage import SegmentSettings, segment_scene

    say = (lambda *_: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    if args.mask and not Path(args.mask).is_file():
        raise InputError(f"mask not found: {args.mask}")
    from .hints import Hints, photo_size

    hints = Hints.from_strings(args.water, args.land, args.scribble)
    settings = SegmentSettings(max_edge=args.max_edge, batch=args.batch, min_changed=args.min_changed,
                               weights=args.weights, sheet=not args.no_sheet,
                               water=hints.water, land=hints.land, scribble=hints.scribble)
    settings.validate()
    src = Path(args.input)
    if hints and src.is_file() and args.out:
        hints.validate(photo_size(src))  # before the new scene folder is made
    scene = _open_or_create(args)
    segment_scene(scene, settings, mask=args.mask, progress=say)
    return 0
