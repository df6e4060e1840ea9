"""A stand-in reflection texture for scenes that have no predicted one yet.

Each column is mirrored about its water boundary (the topmost water pixel of the column's
lowest water run), the flat-mirror image of what stands above the water. The learned
texture of paper §3 replaces it once `stillwave reflect` has run.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..masks import is_water


@nb.njit(cache=True, parallel=True)
def _mirror(photo, wet, out):
    h, w = wet.shape
    for x in nb.prange(w):
        # the boundary: walking up from the bottom, the top of the first water run
        y = h - 1
        while y >= 0 and not wet[y, x]:
            y -= 1
        while y >= 0 and wet[y, x]:
            y -= 1
        b = y + 1  # first water row from the top of that run
        for yy in range(h):
            if yy >= b and b > 0:
                src = b - 1 - (yy - b)
                if src < 0:
                    src = 0
            else:
                src = yy
            for c in range(3):
                out[yy, x, c] = photo[src, x, c]
    return out


def mirror_texture(photo: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: the photo mirrored about the water boundary of each column."""
    if photo.shape[:2] != mask.shape:
        raise ValueError("photo and mask sizes differ")
    out = np.empty_like(photo)
    return _mirror(photo, is_water(mask), out)
