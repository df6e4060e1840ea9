"""The guided upscale of a water probability (paper §2's last step): bilinear to the photo's size,
then a tiled guided filter (He et al.; OpenCV contrib) that aligns the mask's edge with the
photo's. Used by the network's segmentation (infer.py) and by the hints' refinement (hints.py).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["guided_upscale", "sharpen"]


def sharpen(p: np.ndarray, gain: float) -> np.ndarray:
    """Logistic contrast stretch about 0.5 that keeps 0 and 1 fixed (identity for gain 0)."""
    if gain <= 0:
        return p
    lo, hi = 1 / (1 + math.exp(gain / 2)), 1 / (1 + math.exp(-gain / 2))
    q = 1.0 / (1.0 + np.exp(-gain * (p - 0.5)))
    return ((q - lo) * (1.0 / (hi - lo))).astype(np.float32)


def guided_upscale(prob: np.ndarray, guide: np.ndarray, *, radius: int = 8, eps: float = 5e-4, tile: int = 1024,
                   gain: float = 8.0, out_dtype=np.float32) -> np.ndarray:
    """Upscale a low-resolution probability (h, w) float32 to the guide's size (H, W) with
    bilinear interpolation followed by a guided filter (He et al.; cv2.ximgproc) on the
    (H, W, 3) uint8 guide, tile by tile. A guided filter only moves the edges of a mask that
    has edges (He et al.'s "guided feathering" starts from a binary mask), but the network's
    upsampled output ramps over many pixels; so the probability is first contrast-stretched
    (`sharpen`, gain 8: the ramp becomes a few pixels wide) and the filter then aligns that
    edge with the photo's and feathers it (tiles overlap by the filter's reach, so the result
    equals the untiled filter up to float rounding). -> (H, W) float32 in [0, 1], or uint8
    in [0, 255] with ``out_dtype=np.uint8`` (written tile by tile: memory stays bounded)."""
    if prob.ndim != 2 or guide.ndim != 3 or guide.shape[2] != 3:
        raise ValueError(f"guided_upscale: prob (h, w) and guide (H, W, 3) expected, got {prob.shape} and {guide.shape}")
    H, W = guide.shape[:2]
    h, w = prob.shape
    sy, sx = h / H, w / W
    # The blur left by the network scales with the upscale factor, and so does the radius.
    r = max(1, int(round(radius * max(1.0, 1.0 / min(sy, sx)))))
    m = 2 * r + 2  # a box filter of radius r applied twice reaches 2r
    as_u8 = np.dtype(out_dtype) == np.uint8
    out = np.empty((H, W), np.uint8 if as_u8 else np.float32)
    prob = np.ascontiguousarray(prob, dtype=np.float32)
    for y0 in range(0, H, tile):
        for x0 in range(0, W, tile):
            y1, x1 = min(H, y0 + tile), min(W, x0 + tile)
            ya, xa, yb, xb = max(0, y0 - m), max(0, x0 - m), min(H, y1 + m), min(W, x1 + m)
            # The uint8 guide as is: this OpenCV's float32 three-channel path ignored the guide
            # in our tests (tests/segment/test_infer.py), so eps is given in 8-bit units.
            g = np.ascontiguousarray(guide[ya:yb, xa:xb])
            if (h, w) == (H, W):
                src = prob[ya:yb, xa:xb]
            else:
                # Bilinear upsampling with half-pixel centres, as cv2.resize would do it whole.
                gx = ((np.arange(xa, xb, dtype=np.float32) + 0.5) * sx - 0.5).clip(0, w - 1)
                gy = ((np.arange(ya, yb, dtype=np.float32) + 0.5) * sy - 0.5).clip(0, h - 1)
                mx = np.broadcast_to(gx[None, :], (yb - ya, xb - xa)).astype(np.float32)
                my = np.broadcast_to(gy[:, None], (yb - ya, xb - xa)).astype(np.float32)
                src = cv2.remap(prob, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            f = cv2.ximgproc.guidedFilter(g, sharpen(np.ascontiguousarray(src), gain), r, eps * 255.0 * 255.0, -1)
            f = np.clip(f[y0 - ya : y1 - ya, x0 - xa : x1 - xa], 0.0, 1.0)
            out[y0:y1, x0:x1] = np.rint(f * 255.0) if as_u8 else f
    return out
