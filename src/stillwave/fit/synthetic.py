"""Synthetic scenes with known parameters, for tests and bench/fit.py.

The "photo" is our renderer's image of known parameters, with a wave seed and time that differ
from the search's (:data:`TRUTH_SEED`, :data:`TRUTH_TIME`), over a backdrop whose lower part is
water; the reflection texture is the backdrop mirrored at the waterline.
"""

from __future__ import annotations

import numpy as np

from ..params import Params

__all__ = ["TRUTH_SEED", "TRUTH_TIME", "procedural_backdrop", "synthetic_scene"]

TRUTH_SEED = 7
TRUTH_TIME = 2.3


def procedural_backdrop(width: int, height: int, seed: int = 0) -> np.ndarray:
    """(H, W, 3) uint8: sky gradient, a band of hills and blobs of trees, all seeded."""
    rng = np.random.default_rng(seed)
    y = np.linspace(0, 1, height)[:, None, None]
    sky = (1 - y) * np.array([110, 160, 220]) + y * np.array([200, 215, 235])
    img = np.broadcast_to(sky, (height, width, 3)).copy()
    x = np.linspace(0, 1, width)
    ridge = 0.35 + 0.08 * np.sin(2 * np.pi * (x * rng.uniform(1, 3) + rng.random())) + 0.03 * np.sin(13 * x + rng.random())
    rows = np.arange(height)[:, None] / height
    land = rows > ridge[None, :]
    green = np.array([50, 90, 45]) + rng.normal(0, 18, (height, width, 1))
    img[land] = green[land]
    for _ in range(40):
        cx, cy, r = rng.uniform(0, width), rng.uniform(0.3, 0.5) * height, rng.uniform(0.01, 0.04) * width
        yy, xx = np.ogrid[:height, :width]
        blob = (xx - cx) ** 2 + (yy - cy) ** 2 < r * r
        img[blob] = rng.uniform([20, 40, 20], [90, 120, 70])
    return np.clip(img, 0, 255).astype(np.uint8)


def synthetic_scene(
    truth: Params,
    backdrop: np.ndarray,
    *,
    waterline: float = 0.5,
    seed: int = TRUTH_SEED,
    time: float = TRUTH_TIME,
    grid: int = 256,
):
    """-> (SceneImages of the synthetic photo, the photo (H, W, 3) uint8, mask, reflection)."""
    from ..render import RenderSettings, SceneImages, render_frame

    h, w = backdrop.shape[:2]
    row = int(round(waterline * h))
    mask = np.zeros((h, w), np.uint8)
    mask[row:] = 255
    refl = backdrop.copy()
    # mirror the land above the waterline into the water part of the texture
    n = h - row
    src = backdrop[max(0, row - n) : row][::-1]
    refl[row : row + len(src)] = src
    base = SceneImages.from_arrays(backdrop, mask, refl)
    photo = render_frame(base, truth, time, size=(w, h), settings=RenderSettings(grid=grid, seed=seed))
    return SceneImages.from_arrays(photo, mask, refl), photo, mask, refl
