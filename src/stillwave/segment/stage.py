"""The segment stage as a Python call: a scene's water mask (paper §2) -> mask.png, mask_sheet.jpg.

    from stillwave.segment import segment_scene, SegmentSettings
    out = segment_scene("lake/", SegmentSettings(max_edge=1024))
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError
from ..masks import check_water, water_fraction
from ..scene import MASK_FILE, MASK_SHEET_FILE, Scene, as_scene

__all__ = ["SegmentSettings", "SegmentOutput", "segment_scene", "contact_sheet"]


@dataclass(frozen=True)
class SegmentSettings:
    """How the water is found; the defaults are the paper's (and `stillwave segment`'s)."""

    max_edge: int = 2048
    """longest edge of the finest pyramid level (at least 512; smaller is faster; 2048 since issue 15)"""
    batch: int = 4
    """patches per network call"""
    min_changed: int = 1
    """re-segment a patch only if at least this many of its pixels changed (1: the paper's rule)"""
    weights: str | Path | None = None
    """segmentation weights (safetensors) instead of the shipped ones"""
    sheet: bool = True
    """also write the contact sheet mask_sheet.jpg (photo | mask | overlay)"""
    water: tuple[tuple[int, int], ...] = ()
    """hints: "this is water" clicks, (x, y) in photo pixels; the mask is refined around them (segment/hints.py)"""
    land: tuple[tuple[int, int], ...] = ()
    """hints: "this is land" clicks, (x, y) in photo pixels"""
    scribble: str | Path | None = None
    """hints: a photo-sized PNG, blue = water, red = land"""

    def hints(self):
        """The hints as a segment.hints.Hints (false when there are none)."""
        from .hints import Hints

        return Hints(tuple(tuple(int(v) for v in p) for p in self.water),
                     tuple(tuple(int(v) for v in p) for p in self.land), self.scribble)

    def validate(self) -> None:
        if self.weights is not None and not Path(self.weights).is_file():
            raise InputError(f"segmentation weights not found: {self.weights}")
        if self.max_edge < 512:
            raise InputError("--max-edge must be at least 512")
        if self.batch < 1:
            raise InputError("--batch must be at least 1")
        if self.min_changed < 1:
            raise InputError("--min-changed must be at least 1")
        self.hints().validate()  # the points' form and the scribble's file; their place needs the photo


@dataclass(frozen=True)
class SegmentOutput:
    """What segment_scene wrote."""

    mask: Path
    sheet: Path | None
    water_fraction: float
    seconds: float
    source: str
    """'segment' (the network) or 'file:PATH' (the user's mask)"""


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


def _write_sheet(scene: Scene, photo: np.ndarray, mask: np.ndarray) -> Path:
    import io as _io

    from PIL import Image

    from ..io import atomic_write_bytes

    buf = _io.BytesIO()
    Image.fromarray(contact_sheet(photo, mask)).save(buf, format="JPEG", quality=88)
    path = scene.file(MASK_SHEET_FILE)
    atomic_write_bytes(path, buf.getvalue())
    return path


def segment_scene(scene: Scene | str | Path, settings: SegmentSettings = SegmentSettings(), *,
                  mask: str | Path | None = None, progress: Callable[[str], None] | None = None) -> SegmentOutput:
    """Write the scene's water mask: the network's (paper §2), or the user's own ``mask`` file
    (white = water, photo-sized). The network's mask is refused (NoWaterError, nothing written
    but the contact sheet) when it holds almost no water; a user's mask is taken as it is."""
    say = progress or (lambda _m: None)
    settings.validate()
    if mask is not None and not Path(mask).is_file():
        raise InputError(f"mask not found: {mask}")
    scene = as_scene(scene)
    hints = settings.hints()
    if hints:
        hints.validate(scene.size)  # outside the photo, a scribble of another size: refused before any write
    photo = scene.photo()
    t0 = time.perf_counter()
    sheet = None
    if mask is not None:
        from ..io import load_mask

        w, h = scene.size
        m = load_mask(mask, shape=(h, w))
        source = f"file:{mask}"
        if hints:
            from .hints import refine_mask

            m = refine_mask(photo, m, hints)
            source = f"hints on file:{mask}"
        scene.set_mask(m, source=source)
        frac = water_fraction(m)
        say(f"mask from {mask}: {frac * 100:.1f}% water")
        if settings.sheet:
            sheet = _write_sheet(scene, photo, m)
        return SegmentOutput(scene.file(MASK_FILE), sheet, frac, time.perf_counter() - t0, source)

    if hints and scene.has("mask"):
        from .hints import refine_scene_mask

        return refine_scene_mask(scene, photo, hints, sheet=settings.sheet, write_sheet=_write_sheet, say=say)

    from .build import WATER_WEIGHTS, build_water
    from .infer import PatchSettings, segment_water

    net = build_water(settings.weights)
    t0 = time.perf_counter()
    res = segment_water(photo, net=net, settings=PatchSettings(max_edge=settings.max_edge, batch=settings.batch,
                                                               min_changed=settings.min_changed),
                        progress=say)
    if settings.sheet:
        sheet = _write_sheet(scene, photo, res.mask)  # also when no water is found: a look shows why
    mask_out, source = res.mask, "segment"
    if hints:
        from .hints import refine_mask

        mask_out, source = refine_mask(photo, res.mask, hints), "hints on segment"
        if settings.sheet:
            sheet = _write_sheet(scene, photo, mask_out)
    check_water(mask_out)  # before set_mask: a later stage must not trust an empty mask
    scene.set_mask(mask_out, source=source)
    scene.record("segment", weights=str(settings.weights or WATER_WEIGHTS.name), levels=res.levels,
                 patches=res.patches, seconds=round(time.perf_counter() - t0, 2),
                 water_fraction=round(water_fraction(mask_out), 4), **({"hints": hints.record()} if hints else {}))
    scene.save()
    say(f"water: {water_fraction(mask_out) * 100:.1f}% of the photo, {res.seconds:.1f} s; wrote {scene.file(MASK_FILE)}")
    return SegmentOutput(scene.file(MASK_FILE), sheet, water_fraction(mask_out), res.seconds, source)
