"""Reflection texture of a whole photo (paper §3, "Stitching and inpainting").

The photo is cut into 224×224 patches with 80% overlap, each water patch is predicted by the
network, the predictions are blended with Gaussian weights, and the non-water region is
filled by Telea inpainting (OpenCV ``INPAINT_TELEA``). For speed on CPUs the work is done at
a reduced resolution (``work_size``, longest side) and the result is upsampled; docs/REFLECT.md
gives what that costs in quality.
"""

from __future__ import annotations

import math
from typing import Callable, Iterator

import cv2
import numpy as np
import torch

from .. import tiling
from ..errors import NoWaterError
from ..masks import is_water
from .net import ReflectionUNet, fuse_batchnorm, water_mean
from .settings import OVERLAP, PATCH, ReflectSettings  # noqa: F401 (re-exported)

__all__ = [
    "PATCH",
    "OVERLAP",
    "ReflectSettings",
    "patch_origins",
    "gaussian_window",
    "stitch_patches",
    "inpaint_non_water",
    "predict_reflection",
    "headroom",
    "revive_dim_channels",
    "after_stitch",
    "mix_photo",
    "is_achromatic",
]

#: Headroom of the colour-normalised network's texture (:func:`headroom`): the brightest
#: water (this percentile of each pixel's largest channel) is scaled to at most HEADROOM_LEVEL,
#: and above KNEE a pixel's channels are compressed together towards TOP (never reached).
HEADROOM_PERCENTILE = 99.5
HEADROOM_LEVEL = 0.9
KNEE = 0.85
TOP = 250.0 / 255.0


def patch_origins(length: int, patch: int = PATCH, overlap: float = OVERLAP) -> list[int]:
    """Start offsets along one axis so that patches of ``patch`` pixels cover [0, length).

    Stride is ``round(patch·(1 − overlap))``; the last patch is aligned to the end so every
    pixel is covered. A length shorter than the patch gives one origin (the caller pads).
    """
    return tiling.patch_origins(length, patch, int(round(patch * (1.0 - overlap))))


def gaussian_window(patch: int = PATCH, sigma: float = 0.25) -> np.ndarray:
    """(patch, patch) float32 separable Gaussian blending weight, peak 1 at the centre.

    ``sigma`` is a fraction of the patch side. The floor keeps every pixel's weight positive,
    so a pixel seen by a single patch (image corners) is still defined.
    """
    c = (patch - 1) / 2.0
    x = np.arange(patch, dtype=np.float64)
    g = np.exp(-0.5 * ((x - c) / (sigma * patch)) ** 2)
    w = np.outer(g, g)
    return np.maximum(w, 1e-6).astype(np.float32)


def _iter_batches(items: list, n: int) -> Iterator[list]:
    for i in range(0, len(items), n):
        yield items[i : i + n]


def stitch_patches(
    image: np.ndarray,
    water: np.ndarray,
    predict: Callable[[np.ndarray], np.ndarray],
    *,
    overlap: float = OVERLAP,
    sigma: float = 0.25,
    batch: int = 8,
    patch: int = PATCH,
) -> tuple[np.ndarray, np.ndarray]:
    """Predict overlapping patches and blend them with Gaussian weights.

    image: (H, W, 3) float32 in [0, 1], already multiplied by the mask (the network's input).
    water: (H, W) bool, True where a pixel is water; patches without water are skipped.
    predict: (B, patch, patch, 3) float32 -> (B, patch, patch, 3) float32.
    Returns (texture (H, W, 3) float32, weight (H, W) float32); weight 0 where no patch was
    predicted (only pixels of patches without water, which the inpainting fills).
    """
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"stitch_patches: image must be (H, W, 3), got {image.shape}")
    if water.shape != image.shape[:2]:
        raise ValueError(f"stitch_patches: water mask {water.shape} does not match image {image.shape[:2]}")
    h, w = water.shape
    ph, pw = max(h, patch), max(w, patch)
    if (ph, pw) != (h, w):  # smaller than one patch: pad with non-water zeros
        image = np.pad(image, ((0, ph - h), (0, pw - w), (0, 0)))
        water = np.pad(water, ((0, ph - h), (0, pw - w)))
    win = gaussian_window(patch, sigma)
    acc = np.zeros((ph, pw, 3), np.float32)
    wsum = np.zeros((ph, pw), np.float32)
    # Integral image of the water mask: O(1) test of whether a patch holds any water.
    ii = np.pad(water.astype(np.int32).cumsum(0).cumsum(1), ((1, 0), (1, 0)))
    jobs = []
    for y in patch_origins(ph, patch, overlap):
        for x in patch_origins(pw, patch, overlap):
            n = ii[y + patch, x + patch] - ii[y, x + patch] - ii[y + patch, x] + ii[y, x]
            if n > 0:
                jobs.append((y, x))
    for chunk in _iter_batches(jobs, max(1, batch)):
        tiles = np.stack([image[y : y + patch, x : x + patch] for y, x in chunk])
        out = predict(tiles)
        for (y, x), t in zip(chunk, out):
            acc[y : y + patch, x : x + patch] += t * win[..., None]
            wsum[y : y + patch, x : x + patch] += win
    tex = np.where(wsum[..., None] > 0, acc / np.maximum(wsum, 1e-12)[..., None], 0.0).astype(np.float32)
    return tex[:h, :w], wsum[:h, :w]


def _telea(img16: np.ndarray, m8: np.ndarray, radius: int) -> np.ndarray:
    """Telea on each channel of a (H, W, 3) uint16 image.

    OpenCV's 8-bit Telea drifts upwards by about 0.06 levels per pixel of distance (a constant
    colour comes back 40 levels brighter 400 pixels away; its float path is broken), so the
    colours go through 16 bits, where the same drift is 257 times smaller.
    """
    return np.stack([cv2.inpaint(np.ascontiguousarray(img16[..., c]), m8, radius, cv2.INPAINT_TELEA) for c in range(3)], -1)


def inpaint_non_water(tex: np.ndarray, fill: np.ndarray, *, radius: int = 5, coarse_size: int = 1024) -> np.ndarray:
    """Fill the pixels where ``fill`` is True by Telea inpainting (OpenCV INPAINT_TELEA).

    tex: (H, W, 3) uint8; fill: (H, W) bool. Telea's cost grows with the filled area, so when
    the image is much larger than ``coarse_size`` (longest side) the region is first inpainted
    at that size and the upsampled result seeds the full-resolution pass, which then only fills
    a band along the water's edge. Returns (H, W, 3) uint8 with no unfilled pixel.
    """
    if tex.dtype != np.uint8 or tex.ndim != 3 or tex.shape[2] != 3:
        raise ValueError(f"inpaint_non_water: tex must be (H, W, 3) uint8, got {tex.shape} {tex.dtype}")
    if fill.shape != tex.shape[:2]:
        raise ValueError(f"inpaint_non_water: fill mask {fill.shape} does not match {tex.shape[:2]}")
    if not fill.any():
        return tex.copy()
    if fill.all():
        raise NoWaterError("the water mask is empty: there is no water to take a reflection from")
    h, w = fill.shape
    m8 = fill.astype(np.uint8) * 255
    t16 = tex.astype(np.uint16) * 257
    s = coarse_size / max(h, w)
    if s < 0.5:
        cw, ch = max(1, round(w * s)), max(1, round(h * s))
        small = cv2.resize(t16, (cw, ch), interpolation=cv2.INTER_AREA)
        # A coarse pixel is known only if all the fine pixels under it are known.
        msmall = cv2.resize(m8, (cw, ch), interpolation=cv2.INTER_AREA) > 0
        if msmall.all():
            msmall[...] = False  # the water is thinner than a coarse pixel: trust the averages
        coarse = _telea(small, msmall.astype(np.uint8) * 255, radius)
        seed = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_LINEAR)
        t16 = np.where(fill[..., None], seed, t16)
        # Re-inpaint, at full resolution, a band of a few coarse pixels next to the water.
        band = int(math.ceil(3.0 / s))
        near = cv2.dilate((~fill).astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * band + 1, 2 * band + 1))) > 0
        m8 = (fill & near).astype(np.uint8) * 255
    out = _telea(t16, m8, radius)
    return ((out.astype(np.uint32) + 128) // 257).astype(np.uint8)


def _torch_predictor(net: torch.nn.Module, upper: float | None = 1.0) -> Callable[[np.ndarray], np.ndarray]:
    def predict(tiles: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(np.ascontiguousarray(tiles.transpose(0, 3, 1, 2)))
        with torch.inference_mode():
            y = net(x).clamp_(0.0, upper).permute(0, 2, 3, 1).numpy()
        return y

    return predict


def headroom(tex: np.ndarray, water: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32 in [0, TOP]: a texture of unbounded brightness made storable in 8 bits
    without saturating, with each pixel's colour (channel ratios) kept.

    One gain for the whole texture brings the brightest water (HEADROOM_PERCENTILE of each
    pixel's largest channel) down to HEADROOM_LEVEL when it is brighter (a gain the fit's water
    colour absorbs); the few pixels still above KNEE are compressed smoothly towards TOP
    (250/255), so no channel of any pixel reaches 254.
    """
    tex = np.maximum(tex, 0.0).astype(np.float32)
    mx = tex.max(-1)
    ref = float(np.percentile(mx[water], HEADROOM_PERCENTILE)) if water.any() else float(mx.max(initial=0.0))
    if ref > HEADROOM_LEVEL:
        tex *= HEADROOM_LEVEL / ref
        mx *= HEADROOM_LEVEL / ref
    room = TOP - KNEE
    over = mx > KNEE
    if over.any():
        squeezed = KNEE + room * (1.0 - np.exp(-(mx[over] - KNEE) / room))
        tex[over] *= (squeezed / mx[over])[:, None]
    return tex


def mix_photo(tex: np.ndarray, photo: np.ndarray, weight: np.ndarray, water: np.ndarray, share: float,
              blur: float) -> np.ndarray:
    """(1 - share) x the network's texture + share x the photo de-rippled: a Gaussian blur of
    ``blur`` pixels per 1024 of the height, normalised inside the water (``weight``, 0-1), with
    each channel scaled so that its mean over ``water`` is the texture's (the texture's
    brightness is the network's: the photo's darker, tinted water is not what is reflected).
    tex: (H, W, 3) float32; photo: (H, W, 3) uint8 at the same size."""
    if not 0.0 <= share <= 1.0:
        raise ValueError(f"photo_share must be in [0, 1], got {share!r}")
    if blur < 0:
        raise ValueError(f"photo_blur must be >= 0, got {blur!r}")
    if not water.any() or share == 0.0:
        return tex
    p = photo.astype(np.float32) / 255.0
    sig = blur * photo.shape[0] / 1024.0
    if sig > 0:
        den = cv2.GaussianBlur(weight, (0, 0), sig)
        p = cv2.GaussianBlur(p * weight[..., None], (0, 0), sig) / np.maximum(den, 1e-6)[..., None]
    gain = tex[water].mean(axis=0) / np.maximum(p[water].mean(axis=0), 1e-6)
    return ((1.0 - share) * tex + share * p * gain).astype(np.float32)


def revive_dim_channels(tex: np.ndarray, water: np.ndarray, threshold: float) -> np.ndarray:
    """A texture whose dim channels carry the luminance's structure.

    Water absorbs red first: in a deep blue lake the photo's red channel inside the water is
    nearly black, so the texture's red there is a few levels of noise (a per-channel gain, as
    realism_judge's, shows it as pink and cyan blotches), while what the water reflects (snow,
    sky, rock) has structure in every channel. Off by default (ReflectSettings.dim_channel): it
    brings such a texture closer to the paper authors' pale one, but rendered, the water comes
    out paler than the photo's (docs/REFLECT.md). Each channel c keeps its mean over
    ``water``; its structure (value / mean) becomes (1 - w) x its own + w x the luminance's (the
    mean of the three channels, / its mean), w = max(0, 1 - r / threshold), r = its mean / the
    brightest channel's mean. Channels with r >= threshold are unchanged; threshold 0 = off.
    tex: (H, W, 3) float32 >= 0; water: (H, W) bool."""
    if not 0.0 <= threshold < 1.0:
        raise ValueError(f"dim_channel must be in [0, 1), got {threshold!r}")
    if threshold == 0.0 or not water.any():
        return tex
    mu = tex[water].mean(axis=0).astype(np.float64)
    if mu.max() <= 0:
        return tex
    w = np.clip(1.0 - (mu / mu.max()) / threshold, 0.0, 1.0)
    if not w.any():
        return tex
    lum = tex.mean(axis=-1)
    s_lum = lum / max(float(lum[water].mean()), 1e-9)
    out = tex.copy()
    for c in np.nonzero(w)[0]:
        out[..., c] = (1.0 - w[c]) * tex[..., c] + w[c] * mu[c] * s_lum
    return out.astype(np.float32)


def after_stitch(tex: np.ndarray, photo: np.ndarray, weight: np.ndarray, water: np.ndarray, s: ReflectSettings,
                 blur: float | None = None) -> np.ndarray:
    """The stitched network texture's last steps before `headroom`: the photo's share
    (:func:`mix_photo`, ``blur`` instead of ``s.photo_blur`` when given) and the dim channels
    (:func:`revive_dim_channels`); each a no-op at its setting 0."""
    tex = mix_photo(tex, photo, weight, water, s.photo_share, s.photo_blur if blur is None else blur)
    return revive_dim_channels(tex, water, s.dim_channel)


def is_achromatic(photo: np.ndarray, tolerance: int = 2) -> bool:
    """Whether an (H, W, 3) uint8 photo is black and white (grey, or grey stored as RGB, JPEG
    noise allowed): 99% of its pixels have channels within ``tolerance`` levels of each other."""
    a = photo.astype(np.int16)
    spread = a.max(axis=-1) - a.min(axis=-1)
    return float(np.percentile(spread, 99)) <= tolerance


def predict_reflection(
    photo: np.ndarray,
    mask: np.ndarray,
    net: torch.nn.Module | Callable[[np.ndarray], np.ndarray],
    settings: ReflectSettings | None = None,
) -> np.ndarray:
    """The reflection texture of a photo.

    photo: (H, W, 3) uint8 sRGB; mask: (H, W) uint8, 255 = water; net: a ReflectionUNet in
    eval mode, or any (B, 224, 224, 3) float32 -> same predictor. Returns (H, W, 3) uint8 sRGB.
    Memory is bounded by a few copies of the photo at full resolution plus the working-size
    arrays; patches go through the network ``settings.batch`` at a time.
    """
    s = settings or ReflectSettings()
    if photo.ndim != 3 or photo.shape[2] != 3 or photo.dtype != np.uint8:
        raise ValueError(f"predict_reflection: photo must be (H, W, 3) uint8, got {photo.shape} {photo.dtype}")
    if mask.shape != photo.shape[:2] or mask.dtype != np.uint8:
        raise ValueError(f"predict_reflection: mask must be {photo.shape[:2]} uint8, got {mask.shape} {mask.dtype}")
    if not is_water(mask).any():
        raise NoWaterError("the water mask is empty: there is no water to take a reflection from")
    norm_ref = float(getattr(net.cfg, "norm_ref", 0.0)) if isinstance(net, ReflectionUNet) else 0.0
    unet = isinstance(net, ReflectionUNet)
    if unet:
        net = fuse_batchnorm(net)
    # A ReflectionUNet's output is not clamped at 1: headroom() below makes it storable.
    predict = _torch_predictor(net, None if unet else 1.0) if isinstance(net, torch.nn.Module) else net
    h, w = mask.shape
    scale = 1.0 if not s.work_size or max(h, w) <= s.work_size else s.work_size / max(h, w)
    if scale < 1.0:
        ww, wh = max(1, round(w * scale)), max(1, round(h * scale))
        p_small = cv2.resize(photo, (ww, wh), interpolation=cv2.INTER_AREA)
        m_small = cv2.resize(mask, (ww, wh), interpolation=cv2.INTER_AREA)
    else:
        p_small, m_small = photo, mask
    m_f = m_small.astype(np.float32) / 255.0
    x = p_small.astype(np.float32) / 255.0 * m_f[..., None]
    water = is_water(m_small)
    if not water.any():  # a sliver of water vanished in the downscale: keep its strongest pixel
        water = m_small == m_small.max()
    if norm_ref > 0:  # colour-normalised input: divide by the water's mean colour, predict, undo
        mu = water_mean(x, water.astype(np.float32))
        x *= norm_ref / mu
    tex, wsum = stitch_patches(x, water, predict, overlap=s.overlap, sigma=s.sigma, batch=s.batch)
    if norm_ref > 0:
        tex = tex * (mu / norm_ref)
    tex = after_stitch(tex, p_small, m_f, water & (wsum > 0), s)
    if unet:
        tex = headroom(tex, water & (wsum > 0))
    if is_achromatic(p_small):
        # A black-and-white photo has no colour to reflect: whatever hue the network adds is its
        # own (the shipped weights gave a grey photo green-magenta casts up to 22 levels).
        tex = np.repeat(tex.mean(axis=-1, keepdims=True), 3, axis=-1)
    tex8 = np.clip(np.round(tex * 255.0), 0, 255).astype(np.uint8)
    tex8 = inpaint_non_water(tex8, ~water | (wsum <= 0), radius=s.inpaint_radius, coarse_size=s.inpaint_size)
    if scale < 1.0:
        tex8 = cv2.resize(tex8, (w, h), interpolation=cv2.INTER_LINEAR)
    return tex8
