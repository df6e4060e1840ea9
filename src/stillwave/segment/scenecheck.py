"""Is this a photo of water at all? The segmenter's own scene classes say when it is not.

The shipped network is MOSAIC's ADE20K segmenter fine-tuned for water; its other 30 classes
still label a photo sensibly (sky, tree, mountain, wall, person...). A portrait or a room, where
the water head finds a few percent of "water" on hair, a wall or a sleeve, is mostly wall,
ceiling, furniture and person: such a photo is refused (NoWaterError) before any fit, unless its
"water" covers much of it. On the water photos and the authors' scenes checked, those classes
cover at most a tenth of the photo; on a portrait, a room and a retina image, 0.8-0.9.
"""

from __future__ import annotations

import numpy as np

from ..errors import NoWaterError
from ..masks import water_fraction

__all__ = ["CLASS_NAMES", "INDOOR_CLASSES", "NOT_WATER_SCENE", "class_labels", "class_shares", "check_water_scene"]

#: ADE20K ids 0..31 of the MOSAIC R4 / DeepLab top-31 models (0: everything else).
CLASS_NAMES = ("other", "wall", "building", "sky", "floor", "tree", "ceiling", "road", "bed", "window", "grass",
               "cabinet", "sidewalk", "person", "earth", "door", "table", "mountain", "plant", "curtain", "chair",
               "car", "water", "painting", "sofa", "shelf", "house", "sea", "mirror", "rug", "field", "armchair")
#: What a room or a portrait is made of: walls, floors, ceilings, furniture, and people.
INDOOR_CLASSES = ("wall", "floor", "ceiling", "bed", "window", "cabinet", "door", "table", "curtain", "chair",
                  "painting", "sofa", "shelf", "mirror", "rug", "armchair", "person")
#: A photo whose indoor classes cover this share or more, and whose water covers less than
#: WATER_OVERRULES, is no water photo.
NOT_WATER_SCENE = 0.5
#: This much water in the mask overrules the scene classes (a lake seen through a window).
WATER_OVERRULES = 0.2
#: Longest side of the one whole-photo pass that labels the scene.
_SIDE = 512


def _labels(photo: np.ndarray, net) -> np.ndarray | None:
    """(h, w) class ids of one pass of the segmenter's class logits on the photo at 512 px."""
    import cv2
    import torch

    mosaic = getattr(net, "mosaic", None)
    if mosaic is None:
        return None
    h, w = photo.shape[:2]
    s = _SIDE / max(h, w)
    size = (max(32, int(w * s) // 32 * 32), max(32, int(h * s) // 32 * 32))
    small = cv2.resize(photo, size, interpolation=cv2.INTER_AREA)
    x = (torch.from_numpy(small).permute(2, 0, 1)[None].float() - 128.0) / 128.0
    with torch.inference_mode():
        return mosaic(x * net.input_scale)[0].argmax(0).numpy()


def class_labels(photo: np.ndarray, net) -> np.ndarray:
    """(H, W) uint8 class ids (indices of CLASS_NAMES) of the photo's pixels: the one 512-px pass
    brought back to the photo's size; all 0 ("other") for a network without class logits."""
    import cv2

    labels = _labels(photo, net)
    h, w = photo.shape[:2]
    if labels is None:
        return np.zeros((h, w), np.uint8)
    return cv2.resize(labels.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST)


def class_shares(photo: np.ndarray, net) -> dict[str, float] | None:
    """{class name: share of the photo's pixels it labels} from one pass of the segmenter's
    class logits on the photo at 512 px; None for a network without them."""
    labels = _labels(photo, net)
    if labels is None:
        return None
    counts = np.bincount(labels.ravel(), minlength=len(CLASS_NAMES)) / labels.size
    return {name: float(c) for name, c in zip(CLASS_NAMES, counts) if c > 0}


def check_water_scene(photo: np.ndarray, mask: np.ndarray, net) -> None:
    """NoWaterError when the segmenter's classes say the photo is a room or a portrait and its
    mask has little water (see the module's docstring)."""
    frac = water_fraction(mask)
    if frac >= WATER_OVERRULES:
        return
    shares = class_shares(photo, net)
    if not shares:
        return
    indoor = sum(shares.get(c, 0.0) for c in INDOOR_CLASSES)
    if indoor < NOT_WATER_SCENE:
        return
    top = sorted(((v, k) for k, v in shares.items() if k in INDOOR_CLASSES), reverse=True)[:3]
    what = ", ".join(f"{k} {v * 100:.0f}%" for v, k in top)
    raise NoWaterError(
        f"the photo does not look like a photo of water: the segmenter sees a room or a portrait ({what} of "
        f"the photo) and only {frac * 100:.1f}% that might be water; if it does show water, paint a mask "
        "(white = water, same size as the photo) and pass it with --mask FILE, or click the water with "
        "--water X,Y")
