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
from .settings import SegmentSettings

__all__ = ["SegmentOutput", "segment_scene", "contact_sheet"]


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


def _refine_scene_mask(scene: Scene, photo: np.ndarray, hints, *, sheet: bool,
                       say: Callable[[str], None]) -> SegmentOutput:
    """segment_scene's path for hints on a scene that has a mask: that mask refined around the
    hints (hints.refine_mask), written back (mask.png, the contact sheet, provenance)."""
    from .hints import refine_mask

    t0 = time.perf_counter()
    before = scene.mask()
    prev = scene.meta.get("provenance", {}).get("mask", {}).get("source", "")
    out = refine_mask(photo, before, hints)
    check_water(out, what="the mask refined by your hints",
                hint="the hints took away (almost) all the water; nothing was changed")
    source = prev if prev.startswith("hints") else (f"hints on {prev}" if prev else "hints")
    sheet_path = _write_sheet(scene, photo, out) if sheet else None
    scene.set_mask(out, source=source)
    changed = int(np.count_nonzero(out != before))
    scene.record("segment", hints=hints.record(), refined=True, changed_pixels=changed,
                 seconds=round(time.perf_counter() - t0, 2), water_fraction=round(water_fraction(out), 4))
    scene.save()
    say(f"hints: {changed} pixels changed; water {water_fraction(before) * 100:.1f}% -> "
        f"{water_fraction(out) * 100:.1f}% of the photo; wrote {scene.file(MASK_FILE)}")
    return SegmentOutput(scene.file(MASK_FILE), sheet_path, water_fraction(out), time.perf_counter() - t0, source)


def segment_scene(scene: Scene | str | Path, settings: SegmentSettings = SegmentSettings(), *,
                  mask: str | Path | None = None, progress: Callable[[str], None] | None = None) -> SegmentOutput:
    """Write the scene's water mask: the network's (paper §2), or the user's own ``mask`` file
    (white = water, photo-sized). The network's mask is refused (NoWaterError, nothing written
    but the contact sheet) when it holds almost no water; a user's mask is taken as it is."""
    say = progress or (lambda _m: None)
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
        return _refine_scene_mask(scene, photo, hints, sheet=settings.sheet, say=say)

    from .build import WATER_WEIGHTS, build_water
    from .infer import segment_water

    net = build_water(settings.weights)
    t0 = time.perf_counter()
    res = segment_water(photo, net=net, settings=settings,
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
    if not (hints and (hints.water or hints.scribble is not None)):  # a person says where the water is
        from .scenecheck import check_water_scene

        check_water_scene(photo, mask_out, net)
    scene.set_mask(mask_out, source=source)
    scene.record("segment", weights=str(settings.weights or WATER_WEIGHTS.name), levels=res.levels,
                 patches=res.patches, seconds=round(time.perf_counter() - t0, 2),
                 water_fraction=round(water_fraction(mask_out), 4), **({"hints": hints.record()} if hints else {}))
    scene.save()
    say(f"water: {water_fraction(mask_out) * 100:.1f}% of the photo, {res.seconds:.1f} s; wrote {scene.file(MASK_FILE)}")
    return SegmentOutput(scene.file(MASK_FILE), sheet, water_fraction(mask_out), res.seconds, source)
