"""`stillwave segment PHOTO|SCENE [-o DIR] [--mask FILE] [--water X,Y] [--land X,Y] [--scribble PNG]`:
the water mask of a scene (paper §2), and a person's hints on it (segment/hints.py)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from ..options import add_options, from_args
from ..segment.settings import SegmentSettings

__all__ = ["register", "run"]

#: {subcommand: (the settings classes whose fields are its options, its other arguments: which
#: photo or scene, where it goes, a mask made elsewhere, how verbose)}
OPTIONS = {"segment": ((SegmentSettings,), ("input", "out", "mask", "force", "quiet"))}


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
    p.add_argument("--force", action="store_true", help="replace an existing scene in DIR")
    add_options(p, SegmentSettings)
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
    from ..segment.hints import photo_size
    from ..segment.stage import segment_scene

    say = (lambda *_: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    if args.mask and not Path(args.mask).is_file():
        raise InputError(f"mask not found: {args.mask}")
    settings = from_args(SegmentSettings, args)
    hints = settings.hints()
    src = Path(args.input)
    if hints and src.is_file() and args.out:
        hints.validate(photo_size(src))  # before the new scene folder is made
    scene = _open_or_create(args)
    segment_scene(scene, settings, mask=args.mask, progress=say)
    return 0
