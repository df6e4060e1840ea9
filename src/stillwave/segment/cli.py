"""`stillwave segment PHOTO|SCENE [-o DIR] [--mask FILE]`: the water mask of a scene (paper §2)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["register", "run", "contact_sheet", "apply_user_mask"]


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
    p.add_argument("--max-edge", type=int, default=4096, metavar="PX",
                   help="longest edge of the finest pyramid level (default 4096; smaller is faster)")
    p.add_argument("--batch", type=int, default=4, metavar="N", help="patches per network call (default 4)")
    p.add_argument("--min-changed", type=int, default=1, metavar="PX",
                   help="re-segment a patch only if at least PX of its pixels changed by more than 0.2 at the "
                        "previous level (default 1, the paper's rule; larger is faster)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=run)


def contact_sheet(photo: np.ndarray, mask: np.ndarray, *, height: int = 360) -> np.ndarray:
    """A quick look: photo | mask | mask over the photo (water tinted). -> (h, 3w, 3) uint8."""
    import cv2

    H, W = mask.shape
    h = min(height, H)
    w = max(1, round(W * h / H))
    ph = cv2.resize(photo, (w, h), interpolation=cv2.INTER_AREA)
    m = cv2.resize(mask, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)[..., None] / 255.0
    tint = np.array([40, 140, 255], np.float32)
    over = (ph * (1 - 0.55 * m) + tint * 0.55 * m).astype(np.uint8)
    edge = cv2.Canny((m[..., 0] >= 0.5).astype(np.uint8) * 255, 50, 150) > 0
    over[edge] = (255, 255, 0)
    mm = np.repeat((m * 255).astype(np.uint8), 3, axis=2)
    gap = np.full((h, 4, 3), 255, np.uint8)
    return np.concatenate([ph, gap, mm, gap, over], axis=1)


def _write_sheet(scene, photo: np.ndarray, mask: np.ndarray) -> Path:
    from PIL import Image
    import io as _io

    from ..io import atomic_write_bytes

    buf = _io.BytesIO()
    Image.fromarray(contact_sheet(photo, mask)).save(buf, format="JPEG", quality=88)
    path = scene.root / "mask_sheet.jpg"
    atomic_write_bytes(path, buf.getvalue())
    return path


def apply_user_mask(scene, mask_path: str | Path) -> np.ndarray:
    """Put the user's own mask into a scene (any stage may call this for its --mask)."""
    from ..io import load_mask

    w, h = scene.size
    mask = load_mask(mask_path, shape=(h, w))
    scene.set_mask(mask, source=f"file:{mask_path}")
    return mask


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
    from .infer import PatchSettings, check_water, segment_water

    say = (lambda *_: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    if args.mask and not Path(args.mask).is_file():
        raise InputError(f"mask not found: {args.mask}")
    if args.weights and not Path(args.weights).is_file():
        raise InputError(f"segmentation weights not found: {args.weights}")
    if args.max_edge < 512:
        raise InputError("--max-edge must be at least 512")
    if args.batch < 1:
        raise InputError("--batch must be at least 1")
    if args.min_changed < 1:
        raise InputError("--min-changed must be at least 1")
    scene = _open_or_create(args)
    photo = scene.photo()
    if args.mask:
        mask = apply_user_mask(scene, args.mask)
        say(f"mask from {args.mask}: {float((mask >= 128).mean()) * 100:.1f}% water")
    else:
        from .build import WATER_WEIGHTS, build_water

        net = build_water(args.weights)
        t0 = time.perf_counter()
        res = segment_water(photo, net=net, settings=PatchSettings(max_edge=args.max_edge, batch=args.batch,
                                                                   min_changed=args.min_changed),
                            progress=say)
        if not args.no_sheet:
            _write_sheet(scene, photo, res.mask)  # also when no water is found: a look shows why
        check_water(res.mask)  # before set_mask: a later stage must not trust an empty mask
        scene.set_mask(res.mask, source="segment")
        scene.record("segment", weights=str(args.weights or WATER_WEIGHTS.name), levels=res.levels,
                     patches=res.patches, seconds=round(time.perf_counter() - t0, 2),
                     water_fraction=round(res.water_fraction, 4))
        scene.save()
        say(f"water: {res.water_fraction * 100:.1f}% of the photo, {res.seconds:.1f} s; wrote {scene.root / 'mask.png'}")
        return 0
    if not args.no_sheet:
        _write_sheet(scene, photo, mask)
    return 0
