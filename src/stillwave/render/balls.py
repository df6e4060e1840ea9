"""Objects on the water (paper §6 "Applications", Fig. 9a): beach balls riding the waves.

The same model as the viewer's balls (viewer/glsl/balls.glsl.js): a ball is placed at a photo
point (u, v) on the water; its anchor is where the camera ray through (u, v) meets the water
plane y = 0. At time t its centre is the anchor carried by the surface's horizontal
displacement (lambda D at the anchor), BALL_FLOAT radii above the surface height there; its
texture (BALL_GORES coloured / white gores, white caps where |n.y| > BALL_CAP in the ball's own
frame) is tilted so the ball's up axis is the surface normal at the anchor. The displacement
and the height are zero-mean, so the ball stays put on average; every one is periodic in the
loop, so the loop stays exact. Shaded with the scene's SH light (Lambertian irradiance / pi);
seen directly, in the reflection and through the water (render.kernel).

The ball itself (:class:`stillwave.balls.Ball`: place, size, colour, as scene.json stores it) is
the core's, re-exported here with :func:`parse_ball`. No numba here: the CLI and the viewer read
these without compiling anything.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..balls import DEFAULT_BALL_COLOR, DEFAULT_BALL_RADIUS, Ball, parse_ball
from ..errors import InputError
from ..masks import is_water

__all__ = ["Ball", "parse_ball", "ball_anchors", "check_balls_on_water", "balls_array", "DEFAULT_BALL_RADIUS",
           "DEFAULT_BALL_COLOR", "BALL_FLOAT", "BALL_GORES", "BALL_CAP", "BALL_WHITE", "UNDERWATER_LENGTH"]

BALL_FLOAT = 0.5  #: the centre floats this many radii above the local surface
BALL_GORES = 6.0  #: coloured / white panels of a beach ball
BALL_CAP = 0.92  #: |n.y| (ball frame) above this: the white caps
BALL_WHITE = 0.92  #: albedo of the white panels
UNDERWATER_LENGTH = 1.5  #: m: refracted light from a submerged ball fades over this


def ball_anchors(balls: Sequence[Ball], camera) -> np.ndarray:
    """(K, 2) float64: where the camera ray through each ball's (u, v) meets the water plane
    (x, z); NaN at or above the horizon (the viewer's camera.waterPoint, the same arithmetic)."""
    out = np.full((len(balls), 2), np.nan)
    th = camera.tan_half
    for k, b in enumerate(balls):
        sx = (2.0 * b.u - 1.0) * th * camera.aspect
        sy = (1.0 - 2.0 * b.v) * th
        d = camera.forward + sx * camera.right + sy * camera.up
        if d[1] >= -1e-4:
            continue
        t = camera.height / -d[1]
        out[k] = t * d[0], t * d[2]
    return out


def check_balls_on_water(balls: Sequence[Ball], mask: np.ndarray, camera=None) -> None:
    """InputError for a ball whose (u, v) is not on the water (not masks.is_water there, as
    the viewer's click test) or, given the camera, at or above its horizon."""
    h, w = mask.shape
    for k, b in enumerate(balls):
        ix = min(w - 1, max(0, int(b.u * w)))
        iy = min(h - 1, max(0, int(b.v * h)))
        if not is_water(mask[iy, ix]):
            raise InputError(f"ball {k + 1} at u,v = {b.u:g},{b.v:g} is not on the water (the mask there is "
                             f"{int(mask[iy, ix])} of 255); place balls where the mask is white")
        if camera is not None and not np.isfinite(ball_anchors([b], camera)).all():
            raise InputError(f"ball {k + 1} at u,v = {b.u:g},{b.v:g} is at or above this camera's horizon")


def balls_array(balls: Sequence[Ball], cameras: Sequence) -> np.ndarray:
    """(B, K, 6) float64 per camera of the batch: anchor x, z, radius, colour r, g, b (the
    kernel's ball_states input). A ball above a camera's horizon is left out of its frame
    (radius 0)."""
    out = np.zeros((len(cameras), len(balls), 6))
    for i, cam in enumerate(cameras):
        anchors = ball_anchors(balls, cam)
        for k, b in enumerate(balls):
            if np.isfinite(anchors[k]).all():
                out[i, k, 0:2] = anchors[k]
                out[i, k, 2] = b.radius
            out[i, k, 3:6] = b.rgb
    return out
