"""The reflection stage's inference settings and patch geometry, free of torch (so that the
`reflect` command's defaults can be shown without loading the network's libraries);
`stillwave.reflect.infer` re-exports them."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PATCH", "OVERLAP", "InferSettings"]

#: Patch side of the network's training data (paper §3).
PATCH = 224
#: Overlap between neighbouring patches in each dimension (paper §3).
OVERLAP = 0.8


@dataclass(frozen=True)
class InferSettings:
    """How a whole photo is turned into a reflection texture."""

    work_size: int = 1024
    """longest side (pixels) at which patches are predicted; 0 = the photo's own resolution"""
    overlap: float = OVERLAP
    """overlap of neighbouring patches, fraction of the patch side (paper: 0.8)"""
    sigma: float = 0.25
    """standard deviation of the Gaussian blending weight, fraction of the patch side"""
    batch: int = 8
    """patches per network call (bounds memory)"""
    inpaint_radius: int = 5
    """Telea neighbourhood radius in working-resolution pixels"""
    inpaint_size: int = 1024
    """longest side above which large non-water regions are inpainted coarse-to-fine (speed)"""
    balance: float = 0.0
    """plain network (``norm_ref`` 0) only: > 0 scales the input per channel so that its water's
    mean colour is this grey level, and multiplies the prediction back by the same per-channel
    factors (a per-channel gain of the input cannot be told apart from the water colour, so the
    network is shown a balanced water and the photo's colours come back); 0 = the photo as is"""
    photo_share: float = 0.5
    """share of the texture taken from the photo itself, de-rippled (a Gaussian blur of
    ``photo_blur`` inside the water) and brought to the network's per-channel mean; the rest is
    the network's. 0 = the network alone"""
    photo_blur: float = 2.0
    """standard deviation of that blur, in pixels per 1024 of the height"""
    dim_channel: float = 0.0
    """> 0: a channel whose mean over the water is below this fraction of the brightest channel's
    (the red of a deep blue lake) takes its structure partly from the luminance instead of its own
    near-black, noisy values (:func:`stillwave.reflect.infer.revive_dim_channels`). Off by default:
    at 0.4 it brings the authors' glacier lake's texture closer to theirs but its automatic still
    further from the photo (docs/REFLECT.md, eleventh session)"""
