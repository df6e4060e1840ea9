"""The camera of the authors' demo (a three.js PerspectiveCamera), and the wall proxies' footing.

World y up, water plane y = 0; camera at (0, h, 0) looking at (0, h(1 - cos a), h sin a):
forward f = (0, -cos a, sin a), up u = (0, sin a, cos a), right = f x (0, 1, 0).
The photo fills the frame; the vertical field of view is ``fov``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..masks import is_water
from ..params import Params
from .layout import (
    CAM_ASPECT, CAM_FX, CAM_HEIGHT, CAM_RX, CAM_SCALE_U, CAM_SCALE_V, CAM_SIZE, CAM_TAN_HALF, CAM_UX,
)


@dataclass(frozen=True)
class Camera:
    height: float
    angle_deg: float
    fov_deg: float
    aspect: float  # full frame width / height

    @classmethod
    def from_params(cls, p: Params, aspect: float) -> "Camera":
        return cls(p.height, p.angle, p.fov, float(aspect))

    @property
    def forward(self) -> np.ndarray:
        a = math.radians(self.angle_deg)
        return np.array([0.0, -math.cos(a), math.sin(a)])

    @property
    def up(self) -> np.ndarray:
        a = math.radians(self.angle_deg)
        return np.array([0.0, math.sin(a), math.cos(a)])

    @property
    def right(self) -> np.ndarray:
        r = np.cross(self.forward, np.array([0.0, 1.0, 0.0]))
        return r / np.linalg.norm(r)

    @property
    def tan_half(self) -> float:
        return math.tan(math.radians(self.fov_deg) / 2.0)

    def packed(self) -> np.ndarray:
        """(CAM_SIZE,) float64 for the kernels (layout.CAM_*): height, tan_half, aspect, f(3),
        u(3), right(3), and the projection's scales 0.5 / (tan_half * aspect), 0.5 / tan_half
        (so it multiplies)."""
        th = self.tan_half
        out = np.empty(CAM_SIZE, dtype=np.float64)
        out[CAM_HEIGHT] = self.height
        out[CAM_TAN_HALF] = th
        out[CAM_ASPECT] = self.aspect
        out[CAM_FX : CAM_FX + 3] = self.forward
        out[CAM_UX : CAM_UX + 3] = self.up
        out[CAM_RX : CAM_RX + 3] = self.right
        out[CAM_SCALE_U] = 0.5 / (th * self.aspect)
        out[CAM_SCALE_V] = 0.5 / th
        return out

    def rays(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Unit ray directions (..., 3) through normalised image coordinates u (right), v (down)."""
        x = 2.0 * u - 1.0
        y = 1.0 - 2.0 * v
        d = (
            self.forward
            + (x * self.tan_half * self.aspect)[..., None] * self.right
            + (y * self.tan_half)[..., None] * self.up
        )
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def project(self, pts: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> normalised image coordinates (..., 2) (u right, v down)."""
        rel = pts - np.array([0.0, self.height, 0.0])
        cz = rel @ self.forward
        sx = (rel @ self.right) / (cz * self.tan_half * self.aspect)
        sy = (rel @ self.up) / (cz * self.tan_half)
        return np.stack([(sx + 1.0) / 2.0, (1.0 - sy) / 2.0], axis=-1)

    def horizon_v(self) -> float:
        """Normalised image row of the horizon (may lie outside [0, 1]); see horizon_v."""
        return _horizon_v(self.angle_deg, self.fov_deg)


def _horizon_v(angle_deg: float, fov_deg: float) -> float:
    # the direction with y = 0 in the camera's vertical plane: f.y + y * tan_half * u.y = 0,
    # so its NDC y is cot(a) / tan_half
    a = math.radians(angle_deg)
    y_ndc = (math.cos(a) / math.sin(a)) / math.tan(math.radians(fov_deg) / 2)
    return (1.0 - y_ndc) / 2.0


def horizon_v(params: Params) -> float:
    """Normalised image row (0 top, 1 bottom) of the horizon for params' camera; water lies
    below it. May lie outside [0, 1] (a camera looking down sees no horizon)."""
    return _horizon_v(params.angle, params.fov)


#: The boundary map's value for a non-water pixel with no water below it in its column.
NO_BOUNDARY = np.float32(9.0)
#: Footings above this (NDC y; real ones lie in [-1, 1]) are NO_BOUNDARY: no wall stands there.
NO_BOUNDARY_LIMIT = 2.0


@nb.njit(cache=True, parallel=True)
def _boundary_map(wet, out):
    h, w = wet.shape
    for x in nb.prange(w):
        cur = 9.0  # NO_BOUNDARY
        # walk up from the bottom row
        for y in range(h - 1, -1, -1):
            if wet[y, x]:
                out[y, x] = 9.0
                # if the pixel above is non-water, the water/land edge is this pixel's top edge
                cur = 1.0 - 2.0 * (y / h)
            else:
                out[y, x] = cur
    return out


def boundary_map(mask: np.ndarray) -> np.ndarray:
    """(H, W) float32: for each non-water pixel, the NDC y of the water boundary below it in its
    column (the footing of the vertical wall proxy it belongs to); NO_BOUNDARY where there is no
    water below it, and for water pixels. Camera-independent: the footing's world position is
    found per camera by projecting that boundary point onto the water plane (paper §5, step 1).
    """
    if mask.ndim != 2 or mask.dtype != np.uint8:
        raise ValueError(f"mask must be (H, W) uint8, got {mask.shape} {mask.dtype}")
    out = np.empty(mask.shape, dtype=np.float32)
    return _boundary_map(is_water(mask), out)


def water_distance(mask: np.ndarray) -> np.ndarray:
    """(H, W) float32 Euclidean distance (pixels) from each water pixel to the nearest non-water
    pixel; 0 on non-water. A frame with no non-water pixel gets a distance beyond its diagonal."""
    import cv2

    water = is_water(mask).astype(np.uint8)
    if water.all():
        return np.full(mask.shape, float(np.hypot(*mask.shape)) + 2.0, dtype=np.float32)
    return cv2.distanceTransform(water, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float32)


#: Offset of the non-water entries of the march map (see march_map): -(MARCH_OFFSET + footing).
MARCH_OFFSET = 16.0


def march_map(mask: np.ndarray) -> np.ndarray:
    """(H, W) float32: what the reflection march reads, one load per step.

    Water pixels (masks.is_water): their water_distance (> 0, for skipping open water);
    non-water pixels: -(MARCH_OFFSET + boundary_map) (< 0: the wall footing below them, or
    NO_BOUNDARY)."""
    b = boundary_map(mask)
    d = water_distance(mask)
    return np.where(is_water(mask), d, -(MARCH_OFFSET + b)).astype(np.float32)


@nb.njit(cache=True)
def _wall_footings(march, offset, out):
    """Fill out (when given) with the distinct (column, footing) pairs; return how many."""
    h, w = march.shape
    k = 0
    for x in range(w):
        last = np.inf
        for y in range(h - 1, -1, -1):  # footings only change at a boundary, bottom to top
            m = march[y, x]
            if m >= 0.0:
                continue
            yb = -np.float64(m) - offset
            if yb > NO_BOUNDARY_LIMIT or yb == last:
                continue
            last = yb
            if out.shape[0] == 0:  # counting pass
                k += 1
                continue
            seen = False  # the same footing can recur above an island: keep pairs distinct
            for q in range(k - 1, -1, -1):
                if out[q, 0] != x:
                    break
                if out[q, 1] == yb:
                    seen = True
                    break
            if not seen:
                out[k, 0] = x
                out[k, 1] = yb
                k += 1
    return k


def wall_footings(march: np.ndarray) -> np.ndarray:
    """(K, 2) float64: every distinct (column, footing) of the march map's wall proxies.

    A column's walls are the non-water pixels with water below them; their footing is the NDC y
    of that boundary, read exactly as the kernel reads it (from the float32 map). Per camera,
    kernel.wall_reach turns these into the farthest wall foot, so the march can skip rays that
    no wall can stop. Memory O(K), not O(pixels) (a 16000 x 9000 map has a few thousand)."""
    # counting pass: without the table the dedup can't look back, so this over-counts repeats
    n = _wall_footings(march, MARCH_OFFSET, np.zeros((0, 2), dtype=np.float64))
    out = np.empty((n, 2), dtype=np.float64)
    k = _wall_footings(march, MARCH_OFFSET, out)
    return out[:k]
