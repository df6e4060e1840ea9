"""The detail term's image statistic (energy.py's crop, finedetail.py's windows): the mean
luminance-gradient magnitude of the water at a few box-downsampling scales, and the distance
between a render's and the photo's.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["DETAIL_SCALES", "scaled_water", "gradient_means", "detail_term"]

#: Box-downsampling factors at which the detail term compares gradient magnitudes.
DETAIL_SCALES = (1, 2, 4)


def _luma(frames: np.ndarray) -> np.ndarray:
    f = np.asarray(frames, dtype=np.float32)
    return (0.299 * f[..., 0] + 0.587 * f[..., 1] + 0.114 * f[..., 2]) / 255.0


def scaled_water(water: np.ndarray, k: int) -> np.ndarray:
    """``water`` ((h, w) bool) box-downsampled by ``k``: a cell is water when most of it is (the
    cells gradient_means averages over at that scale)."""
    h, w = water.shape
    hh, ww = (h // k) * k, (w // k) * k
    return water[:hh, :ww].reshape(hh // k, k, ww // k, k).mean(axis=(1, 3)) > 0.5


def gradient_means(frames: np.ndarray, water: np.ndarray, scales: Sequence[int] = DETAIL_SCALES) -> np.ndarray:
    """(B, len(scales)) mean luminance-gradient magnitude inside ``water`` ((h, w) bool) of
    (B, h, w, 3) frames, after box-downsampling by each scale."""
    lum = _luma(frames)
    b, h, w = lum.shape
    out = np.zeros((b, len(scales)), np.float64)
    for j, k in enumerate(scales):
        hh, ww = (h // k) * k, (w // k) * k
        l = lum[:, :hh, :ww].reshape(b, hh // k, k, ww // k, k).mean(axis=(2, 4))
        m = scaled_water(water, k)
        if not m.any():
            continue
        gy, gx = np.gradient(l, axis=(1, 2))
        out[:, j] = np.hypot(gx, gy)[:, m].mean(axis=1)
    return out


def detail_term(frame_grads: np.ndarray, target_grads: np.ndarray, eps: float = 1e-4) -> np.ndarray:
    """(B,) mean over scales of |log((g_render + eps) / (g_photo + eps))| (gradient_means' rows)."""
    return np.abs(np.log((frame_grads + eps) / (np.asarray(target_grads)[None] + eps))).mean(axis=1)
