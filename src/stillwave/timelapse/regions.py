"""The region-aware colour transfer (``--transfer regions``, the default): sky, land and water
recoloured each after the reference's own sky, land and water (the paper's kind of transfer,
He et al. 2019, is semantic; this is its statistical counterpart).

Regions: the photo's water is the scene's mask, the reference's the segmenter's; sky is the
shipped segmenter's ADE20K "sky" class (segment/scenecheck.class_labels), land the rest. Each
region of the photo gets POT's linear optimal-transport map (transfer.linear_map) fitted on that
region's pixels of both images; where the reference shows no water, the water takes the sky's
map, as a mirror would; a region the reference lacks takes the global map. The maps are blended
with the regions' feathered weights (a Gaussian of 2 % of the longest side), so no seam shows
at a region's edge. The same weights, computed on any photo-sized image (the reflection
texture: its water pixels take the water's map, what the mirror shows there), move that image
as they move the photo.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..masks import is_water

__all__ = ["REGIONS", "region_map", "region_masks"]

REGIONS = ("water", "sky", "land")
#: Fewer pixels than this in a region of either image: that region takes the global map.
_MIN_PIXELS = 500
#: The reference is segmented at this longest side (its regions' colours, not their detail).
_REF_SIDE = 768
#: Feathering of the region weights: a Gaussian of this share of the longest side.
_FEATHER = 0.02


def _net():
    from ..segment.build import build_water

    return build_water()


def region_masks(img: np.ndarray, water: np.ndarray, net) -> dict[str, np.ndarray]:
    """{region: bool (H, W)} of ``img`` with its ``water`` (bool): sky from the segmenter's classes."""
    from ..segment.scenecheck import CLASS_NAMES, class_labels

    sky = (class_labels(img, net) == CLASS_NAMES.index("sky")) & ~water
    return {"water": water, "sky": sky, "land": ~water & ~sky}


def _reference_masks(ref: np.ndarray, net) -> dict[str, np.ndarray] | None:
    import cv2

    from ..segment.infer import segment_water

    h, w = ref.shape[:2]
    if min(h, w) < 32:
        return None
    s = min(1.0, _REF_SIDE / max(h, w))
    small = ref if s >= 1.0 else cv2.resize(ref, (max(32, int(w * s)), max(32, int(h * s))), interpolation=cv2.INTER_AREA)
    water = cv2.resize(is_water(segment_water(small, net=net).mask).astype(np.uint8), (w, h),
                       interpolation=cv2.INTER_NEAREST) > 0
    return region_masks(ref, water, net)


def region_map(photo: np.ndarray, mask: np.ndarray, reference: np.ndarray, *, seed: int = 0, net=None) -> Callable:
    """The colour map of a look: a function of a photo-sized (H, W, 3) uint8 image (the photo,
    its reflection texture) that recolours each region after the reference's (module docstring)."""
    import cv2

    from .transfer import linear_map

    net = net if net is not None else _net()
    water = is_water(mask)
    glob = linear_map(photo, reference, seed=seed)
    theirs = _reference_masks(reference, net)
    if theirs is None:
        return glob
    ours = region_masks(photo, water, net)
    maps: dict[str, Callable] = {}
    for k in REGIONS:
        if ours[k].sum() >= _MIN_PIXELS and theirs[k].sum() >= _MIN_PIXELS:
            maps[k] = linear_map(photo[ours[k]][None], reference[theirs[k]][None], seed=seed)
    if "water" not in maps and "sky" in maps and theirs["water"].sum() < _MIN_PIXELS:
        maps["water"] = maps["sky"]  # a reference without water: the water mirrors the sky's change

    def apply(img: np.ndarray) -> np.ndarray:
        h, w = img.shape[:2]
        if img is photo:  # its regions are known: no second pass of the segmenter
            regions = ours
        else:
            wet = water if water.shape == (h, w) else cv2.resize(water.astype(np.uint8), (w, h),
                                                                  interpolation=cv2.INTER_NEAREST) > 0
            regions = region_masks(img, wet, net)
        sigma = _FEATHER * max(h, w)
        out = np.zeros((h, w, 3), np.float32)
        total = np.zeros((h, w), np.float32)
        for k, m in maps.items():
            wk = cv2.GaussianBlur(regions[k].astype(np.float32), (0, 0), sigma)
            out += wk[..., None] * m(img).astype(np.float32)
            total += wk
        rest = np.clip(1.0 - total, 0.0, None)  # regions without a map of their own: the global one
        if rest.max() > 0:
            out += rest[..., None] * glob(img).astype(np.float32)
            total += rest
        return np.clip(np.rint(out / np.maximum(total, 1e-6)[..., None]), 0, 255).astype(np.uint8)

    return apply
