"""A beach ball on the water (paper §6 "Applications", Fig. 9a), as scene.json stores it.

The record only: where the ball is (a photo point), its size and colour, its JSON form and the
CLI's ``--ball`` text. How it floats, and how it is drawn, is render.balls' (and the viewer's,
viewer/glsl/balls.glsl.js). Free of numpy and numba: the scene, the CLI and the viewer read it
without importing the renderer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import InputError

__all__ = ["Ball", "parse_ball", "DEFAULT_BALL_RADIUS", "DEFAULT_BALL_COLOR"]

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
