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

No numba here: the CLI, the scene and the viewer read these without compiling anything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..masks import WATER_THRESHOLD

__all__ = ["Ball", "parse_ball", "ball_anchors", "check_balls_on_water", "balls_array", "DEFAULT_BALL_RADIUS",
           "DEFAULT_BALL_COLOR", "BALL_FLOAT", "BALL_GORES", "BALL_CAP", "BALL_WHITE", "UNDERWATER_LENGTH"]

BALL_FLOAT = 0.5  #: the centre floats this many radii above the local surface
BALL_GORES = 6.0  #: coloured / white panels of a beach ball
BALL_CAP = 0.92  #: |n.y| (ball frame) above this: the white caps
BALL_WHITE = 0.92  #: albedo of the white panels
UNDERWATER_LENGTH = 1.5  #: m: refracted light from a submerged ball fades over this
DEFAULT_BALL_RADIUS = 0.5  #: m (the viewer's radius slider starts here)
DEFAULT_BALL_COLOR = "#e8312a"  #: the viewer's colour picker's start


@dataclass(frozen=True)
class Ball:
    """A beach ball at photo point (u, v) (full frame, [0, 1], u right, v down) on the water."""

    u: float
    v: float
    radius: float = DEFAULT_BALL_RADIUS
    """metres"""
    color: str = DEFAULT_BALL_COLOR
    """'#rrggbb' (any CSS colour name is accepted and stored as hex)"""

    def __post_init__(self) -> None:
        for name in ("u", "v"):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and 0.0 <= x <= 1.0):
                raise InputError(f"ball {name} = {x!r}: photo coordinates go from 0 to 1")
        if not (isinstance(self.radius, (int, float)) and math.isfinite(self.radius) and 0.0 < self.radius <= 100.0):
            raise InputError(f"ball radius {self.radius!r}: give metres, more than 0 and at most 100")
        object.__setattr__(self, "u", float(self.u))
        object.__setattr__(self, "v", float(self.v))
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "color", _hex(self.color))

    @property
    def rgb(self) -> tuple[float, float, float]:
        """The colour in [0, 1] (the viewer's hexColor)."""
        c = self.color
        return int(c[1:3], 16) / 255.0, int(c[3:5], 16) / 255.0, int(c[5:7], 16) / 255.0

    def to_json(self) -> dict:
        return {"u": self.u, "v": self.v, "radius": self.radius, "color": self.color}

    @classmethod
    def from_json(cls, obj) -> "Ball":
        if not isinstance(obj, dict) or "u" not in obj or "v" not in obj:
            raise InputError(f"a ball is an object with u, v (and radius, color), got {obj!r}")
        return cls(obj["u"], obj["v"], obj.get("radius", DEFAULT_BALL_RADIUS), obj.get("color", DEFAULT_BALL_COLOR))


def _hex(color: str) -> str:
    from PIL import ImageColor

    if not isinstance(color, str):
        raise InputError(f"ball colour {color!r}: give #rrggbb or a colour name")
    text = color.strip()
    if len(text) in (3, 6) and all(ch in "0123456789abcdefABCDEF" for ch in text):
        text = "#" + text
    try:
        r, g, b = ImageColor.getrgb(text)[:3]
    except ValueError:
        raise InputError(f"ball colour {color!r}: give #rrggbb or a colour name such as red") from None
    return f"#{r:02x}{g:02x}{b:02x}"


def parse_ball(text: str) -> Ball:
    """``U,V[,RADIUS[,COLOUR]]`` (the CLI's --ball)."""
    parts = [x.strip() for x in text.split(",")]
    if not 2 <= len(parts) <= 4:
        raise InputError(f"--ball {text!r}: expected U,V[,RADIUS[,COLOUR]], e.g. 0.5,0.8,0.6,#ffcc00")
    try:
        u, v = float(parts[0]), float(parts[1])
        radius = float(parts[2]) if len(parts) > 2 and parts[2] else DEFAULT_BALL_RADIUS
    except ValueError:
        raise InputError(f"--ball {text!r}: U, V and RADIUS are numbers, e.g. 0.5,0.8,0.6,#ffcc00") from None
    color = parts[3] if len(parts) > 3 and parts[3] else DEFAULT_BALL_COLOR
    return Ball(u, v, radius, color)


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
    """InputError for a ball whose (u, v) is not on the water (mask < WATER_THRESHOLD there, as
    the viewer's click test) or, given the camera, at or above its horizon."""
    h, w = mask.shape
    for k, b in enumerate(balls):
        ix = min(w - 1, max(0, int(b.u * w)))
        iy = min(h - 1, max(0, int(b.v * h)))
        if mask[iy, ix] < WATER_THRESHOLD:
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
