"""The reflect stage's settings: one frozen dataclass that is the `stillwave reflect` command's
options, the Python API's argument and the whole-photo inference's configuration (paper §3,
"Stitching and inpainting"). Free of torch, so that building the command line stays fast.

The first fields are what a user tunes; the stitching and inpainting numbers (the paper's, or
chosen by bench/reflect.py) are marked ``experimental``: accepted, not shown in ``--help``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..options import Validated, setting

__all__ = ["PATCH", "OVERLAP", "ReflectSettings"]

#: Patch side of the network's training data (paper §3).
PATCH = 224
#: Overlap between neighbouring patches in each dimension (paper §3).
OVERLAP = 0.8


@dataclass(frozen=True)
class ReflectSettings(Validated):
    """How the texture is predicted (the defaults are `stillwave reflect`'s)."""

    work_size: int = setting(1024, metavar="PX")
    """longest side in pixels at which patches are predicted (0 = the photo's own resolution, much
    slower; otherwise at least 224)"""
    weights: str | Path | None = setting(None, metavar="FILE")
    """other network weights (safetensors with a JSON beside it) instead of the shipped ones"""
    check_sha256: bool = setting(True, flag="--no-check")
    """refuse weights without a JSON beside them whose sha256 matches"""
    threads: int = setting(0, metavar="N", help_default=False)
    """torch threads (0 = torch's default)"""
    photo_share: float = setting(0.5, metavar="F")
    """share of the texture taken from the photo itself, de-rippled by a small blur inside the
    water and brought to the network's mean colour per channel; the rest is the network's
    (0 = the network alone, 1 = the blurred photo alone)"""
    photo_blur: float = setting(2.0, metavar="PX")
    """the de-rippling blur of that share: standard deviation in pixels per 1024 of the photo's
    height"""

    overlap: float = setting(OVERLAP, experimental=True)
    """overlap of neighbouring patches, fraction of the patch side (paper: 0.8)"""
    sigma: float = setting(0.25, experimental=True)
    """standard deviation of the Gaussian blending weight, fraction of the patch side"""
    batch: int = setting(8, experimental=True)
    """patches per network call (bounds memory)"""
    inpaint_radius: int = setting(5, experimental=True)
    """Telea neighbourhood radius in working-resolution pixels"""
    inpaint_size: int = setting(1024, experimental=True)
    """longest side above which large non-water regions are inpainted coarse-to-fine (speed)"""
    dim_channel: float = setting(0.0, experimental=True)
    """> 0: a channel whose mean over the water is below this fraction of the brightest channel's
    (the red of a deep blue lake: a few levels of noise) takes its structure partly from the
    luminance (stillwave.reflect.infer.revive_dim_channels). Off by default: it brings the
    authors' glacier lake's texture closer to theirs, but the rendered water comes out paler
    than the photo's (docs/REFLECT.md)"""

    def validate(self) -> None:
        if self.work_size < 0 or (0 < self.work_size < PATCH):
            raise InputError(f"--work-size must be 0 or at least {PATCH}, got {self.work_size}")
        if self.weights is not None and not Path(self.weights).is_file():
            raise InputError(f"weights file not found: {self.weights}")
        if self.threads < 0:
            raise InputError(f"--threads must be 0 or positive, got {self.threads}")
        if not 0.0 <= self.photo_share <= 1.0:
            raise InputError(f"--photo-share must be in [0, 1], got {self.photo_share}")
        if not 0.0 <= self.photo_blur <= 64.0:
            raise InputError(f"--photo-blur must be in [0, 64] pixels per 1024 of the height, got {self.photo_blur}")
        if not (0.0 <= self.overlap < 1.0 and round(PATCH * (1.0 - self.overlap)) >= 1):
            raise InputError(f"--overlap must be in [0, 1) with a stride of at least one pixel, got {self.overlap}")
        if not self.sigma > 0.0:
            raise InputError(f"--sigma must be positive, got {self.sigma}")
        if self.batch < 1:
            raise InputError(f"--batch must be at least 1, got {self.batch}")
        if self.inpaint_radius < 1:
            raise InputError(f"--inpaint-radius must be at least 1, got {self.inpaint_radius}")
        if self.inpaint_size < 1:
            raise InputError(f"--inpaint-size must be at least 1, got {self.inpaint_size}")
        if not 0.0 <= self.dim_channel < 1.0:
            raise InputError(f"--dim-channel must be in [0, 1), got {self.dim_channel}")
