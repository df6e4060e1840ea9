"""The colour term of the energy (paper §4.1): Hellinger distance of 24×8×8 HSV histograms.

Bins follow OpenCV's 8-bit HSV (hue 0–180, saturation and value 0–256), so the distance equals
``cv2.compareHist(h1, h2, cv2.HISTCMP_HELLINGER)`` on ``cv2.calcHist`` histograms with those
ranges; the tests check that. Vectorised over a batch with one ``bincount``.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["HUE_BINS", "SAT_BINS", "VAL_BINS", "N_BINS", "hsv_histograms", "hellinger", "histogram_distance"]

HUE_BINS, SAT_BINS, VAL_BINS = 24, 8, 8
N_BINS = HUE_BINS * SAT_BINS * VAL_BINS
_HUE_RANGE = 180  # OpenCV's 8-bit hue is degrees / 2


def _check_images(imgs: np.ndarray) -> np.ndarray:
    imgs = np.asarray(imgs)
    if imgs.ndim == 3:
        imgs = imgs[None]
    if imgs.ndim != 4 or imgs.shape[-1] != 3 or imgs.dtype != np.uint8:
        raise ValueError(f"expected (B, H, W, 3) or (H, W, 3) uint8 sRGB images, got {imgs.shape} {imgs.dtype}")
    return imgs


def hsv_histograms(imgs: np.ndarray) -> np.ndarray:
    """(B, H, W, 3) or (H, W, 3) uint8 sRGB -> (B, 1536) float64 pixel counts, bins [h, s, v] in C order."""
    imgs = _check_images(imgs)
    b = imgs.shape[0]
    # cvtColor on one tall image converts the whole batch in one call
    hsv = cv2.cvtColor(np.ascontiguousarray(imgs.reshape(-1, imgs.shape[2], 3)), cv2.COLOR_RGB2HSV)
    hsv = hsv.reshape(b, -1, 3).astype(np.int32)
    idx = (hsv[..., 0] * HUE_BINS // _HUE_RANGE) * (SAT_BINS * VAL_BINS)
    idx += (hsv[..., 1] * SAT_BINS >> 8) * VAL_BINS
    idx += hsv[..., 2] * VAL_BINS >> 8
    idx += (np.arange(b, dtype=np.int32) * N_BINS)[:, None]
    return np.bincount(idx.ravel(), minlength=b * N_BINS).reshape(b, N_BINS).astype(np.float64)


def hellinger(h1: np.ndarray, h2: np.ndarray) -> np.ndarray:
    """Hellinger distance of histograms (..., n) as the paper writes it (= OpenCV's HISTCMP_HELLINGER).

    sqrt(1 - sum(sqrt(x_i y_i)) / sqrt(sum x_i * sum y_i)), clipped at 0 against rounding.
    """
    h1 = np.asarray(h1, dtype=np.float64)
    h2 = np.asarray(h2, dtype=np.float64)
    s = np.sqrt(h1.sum(-1) * h2.sum(-1))
    bc = np.sqrt(h1 * h2).sum(-1) / np.where(s > 0, s, 1.0)
    return np.sqrt(np.clip(1.0 - bc, 0.0, None))


def histogram_distance(imgs: np.ndarray, target: np.ndarray) -> np.ndarray:
    """E_C for each image of a batch against one target image (both uint8 sRGB) -> (B,) float64."""
    return hellinger(hsv_histograms(imgs), hsv_histograms(target)[0])
