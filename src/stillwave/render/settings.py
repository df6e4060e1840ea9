"""The render stage's settings: how a loop or a still of a scene is rendered (not what: the
parameters are the scene's). They define `stillwave render`'s options (stillwave.options).

    from stillwave.render import render_video, VideoSettings
    render_video(scene, "loop.mp4", VideoSettings(seconds=4, fps=24, size=(640, 360)))
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from ..errors import InputError
from ..options import Validated, setting
from .balls import Ball, parse_ball
from .frames import RenderSettings
from .kernel import FRESNEL_MODES
from .spectrum import SPECTRA

__all__ = ["VideoSettings", "StillSettings", "parse_size", "check_rate", "MAX_FPS", "parse_balls"]

_R = RenderSettings()

#: Highest frame rate a loop may have: what displays show (120 Hz); more only multiplies the frames.
MAX_FPS = 120.0


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` (the CLI's --size), each side 16..16384."""
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1920x1080") from None
    if not (16 <= w <= 16384 and 16 <= h <= 16384):
        raise InputError(f"--size {text!r}: each side must be between 16 and 16384 pixels")
    return w, h


def check_rate(seconds: float, fps: float, seconds_flag: str = "--seconds") -> None:
    """InputError unless ``seconds`` and ``fps`` are positive numbers and ``fps`` <= MAX_FPS."""
    if not (seconds > 0 and fps > 0):  # also False for NaN
        raise InputError(f"{seconds_flag} and --fps must be positive")
    if not fps <= MAX_FPS:
        raise InputError(f"--fps {fps:g}: at most {MAX_FPS:g} frames per second (no display shows more; "
                         f"{fps:g} fps for {seconds:g} s would be {fps * seconds:.0f} frames to render)")


def parse_balls(texts: Sequence[str]) -> tuple[Ball, ...] | None:
    """The repeated --ball values; none given: None (the scene's own balls)."""
    return tuple(parse_ball(t) for t in texts) if texts else None


@dataclass(frozen=True)
class _Renderer(Validated):
    """What loops and stills share. ``balls``: None keeps the scene's own (scene.json), () none."""

    size: tuple[int, int] | None = setting(None, parse=parse_size, metavar="WxH")
    """output size (default: the photo's, longest side at most 1920); another aspect is centre-cropped"""
    seconds: float = 8.0
    """loop length in seconds (a still is a frame of that loop)"""
    index: int = 0
    """which parameter set of a time-lapse scene to render"""
    grid: int = _R.grid
    """FFT grid per side, a power of two"""
    spectrum: str = setting(_R.spectrum, choices=tuple(SPECTRA))
    """wave spectrum (elfouhaily: the authors' demo's)"""
    seed: int = _R.seed
    """seed of the wave phases"""
    march_steps: int = _R.march_steps
    """screen-space steps of the reflection march"""
    fresnel: str = setting(_R.fresnel, choices=tuple(FRESNEL_MODES))
    """Fresnel term (dielectric: exact, n = 1.333; schlick: F0 = 0.02, the demo's)"""
    balls: tuple[Ball, ...] | None = setting(None, flag="--ball", repeat=True, parse=parse_balls,
                                             metavar="U,V[,RADIUS[,COLOUR]]")
    """a beach ball floating on the water at photo point U,V (0..1, on the water), RADIUS metres
    (default 0.5), COLOUR #rrggbb or a name (default #e8312a); repeatable; replaces the scene's
    balls in scene.json (which `view` shows too)"""

    def validate(self) -> None:
        self.render_settings()

    def render_settings(self) -> RenderSettings:
        try:
            return RenderSettings(grid=self.grid, spectrum=self.spectrum, seed=self.seed, loop_seconds=self.seconds,
                                  march_steps=self.march_steps, fresnel=self.fresnel)
        except ValueError as e:
            raise InputError(str(e)) from None


@dataclass(frozen=True)
class VideoSettings(_Renderer):
    """A seamless loop: ``seconds`` at ``fps``; the frame after the last is the first again."""

    fps: float = 30.0
    """frames per second (at most 120)"""

    def validate(self) -> None:
        check_rate(self.seconds, self.fps)
        super().validate()


@dataclass(frozen=True)
class StillSettings(_Renderer):
    """One frame of the loop, at ``time`` seconds."""

    time: float = 0.0
    """time of a .png still, in seconds"""

    def validate(self) -> None:
        if not self.seconds > 0:
            raise InputError("--seconds and --fps must be positive")
        super().validate()
