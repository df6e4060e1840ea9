"""The segment stage's settings: one frozen dataclass that is the `stillwave segment` command's
options, the Python API's argument and the progressive patch framework's configuration (paper
§2). Free of torch, so that building the command line stays fast.

The framework's own numbers (patch size, overlap, guided filter, ...) are the paper's or were
chosen by bench/segment.py; they are marked ``experimental``: accepted, not shown in ``--help``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..options import Validated, setting

__all__ = ["SegmentSettings"]


def _points(what: str):
    def parse(strings: tuple[str, ...]) -> tuple[tuple[int, int], ...]:
        from .hints import parse_point

        return tuple(parse_point(s, what=what) for s in strings)

    return parse


@dataclass(frozen=True)
class SegmentSettings(Validated):
    """How the water is found; the defaults are the paper's (and `stillwave segment`'s)."""

    max_edge: int = setting(2048, metavar="PX")
    """longest edge of the finest pyramid level (at least 512; smaller is faster)"""
    batch: int = setting(4, metavar="N")
    """patches per network call"""
    min_changed: int = setting(1, metavar="PX")
    """re-segment a patch only if at least this many of its pixels changed by more than 0.2 at the
    previous level (1: the paper's rule; larger is faster)"""
    weights: str | Path | None = setting(None, metavar="FILE")
    """segmentation weights (safetensors) instead of the shipped ones"""
    sheet: bool = setting(True, flag="--no-sheet")
    """write the contact sheet mask_sheet.jpg (photo | mask | overlay)"""
    water: tuple[tuple[int, int], ...] = setting((), metavar="X,Y", repeat=True, parse=_points("--water"))
    """hint: this pixel of the photo (x to the right, y down) is water; the mask is refined around it
    (repeatable). On a scene that has a mask, that mask is refined"""
    land: tuple[tuple[int, int], ...] = setting((), metavar="X,Y", repeat=True, parse=_points("--land"))
    """hint: this pixel is not water (repeatable)"""
    scribble: str | Path | None = setting(None, metavar="PNG")
    """hints painted on a photo-sized PNG: blue = water, red = land, other pixels no hint"""

    patch: int = setting(512, experimental=True)
    """patch side in pixels; also the coarsest level's largest longest edge"""
    overlap: float = setting(0.5, experimental=True)
    """overlap between neighbouring patches (0.5 = a stride of half a patch)"""
    threshold: float = setting(0.2, experimental=True)
    """a patch is segmented again where some pixel's probability changed by more than this"""
    gf_radius: int = setting(8, experimental=True)
    """guided-filter radius in pixels of the output, at a 1:1 upscale (scaled with the factor)"""
    gf_eps: float = setting(5e-4, experimental=True)
    """guided-filter regulariser, for a guide scaled to [0, 1]"""
    gf_gain: float = setting(8.0, experimental=True)
    """logistic contrast gain applied to the probability before the guided filter (0: none)"""
    gf_tile: int = setting(1024, experimental=True)
    """output tile side for the guided filter (bounds memory on 8K and larger photos)"""
    drop_unsure: bool = setting(True, flag="--keep-unsure", experimental=True)
    """remove separate water bodies the network is nowhere sure of (drop_unsure_bodies)"""
    upscale_small: bool = setting(True, flag="--no-upscale-small", experimental=True)
    """a photo whose longest edge is below ``patch`` is enlarged to it for the network (rather than
    edge-mirrored into the patch)"""
    soft_band: float = setting(3.0, experimental=True)
    """soft mask values (below the water threshold) farther from any water than this many
    guided-filter radii are set to 0 (confine_soft_edge); 0 keeps them all"""

    def hints(self):
        """The hints as a segment.hints.Hints (false when there are none)."""
        from .hints import Hints

        return Hints(tuple(tuple(int(v) for v in p) for p in self.water),
                     tuple(tuple(int(v) for v in p) for p in self.land), self.scribble)

    def validate(self) -> None:
        if self.weights is not None and not Path(self.weights).is_file():
            raise InputError(f"segmentation weights not found: {self.weights}")
        if self.patch < 64:
            raise InputError("--patch must be at least 64")
        if self.max_edge < self.patch:
            raise InputError(f"--max-edge must be at least {self.patch}")
        if self.batch < 1:
            raise InputError("--batch must be at least 1")
        if self.min_changed < 1:
            raise InputError("--min-changed must be at least 1")
        if not 0.0 <= self.overlap < 1.0:
            raise InputError(f"--overlap must be in [0, 1), got {self.overlap}")
        if self.gf_radius < 1 or self.gf_tile < 64 or self.gf_eps <= 0 or self.gf_gain < 0 or self.soft_band < 0:
            raise InputError("the guided filter's settings must be positive (--gf-radius, --gf-tile, --gf-eps, "
                             "--gf-gain, --soft-band)")
        self.hints().validate()  # the points' form and the scribble's file; their place needs the photo
