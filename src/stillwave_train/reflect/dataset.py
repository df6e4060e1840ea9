"""Synthetic training pairs for the reflection network (paper §3 and supplemental "Dataset for
texture image generation").

A natural image flipped upside down is the reflection texture of a frame whose water boundary
is a straight line; random parameters (water colour from a blue-ish HSV region, SH from random
colours on points of the upper hemisphere) render a 224×224 water patch lying entirely below
the boundary with our own renderer. (rendered patch, texture patch) is one pair. Masks, which
the paper draws from COCO annotations, are random shapes and their inverses, drawn at training
time (:func:`random_mask`). The held-out split is by source image.

Shards are written atomically as ``DIR/{train,heldout}/shard-NNNNN.npz`` and each shard's
content depends only on (seed, split, shard index), so generation is resumable, can run in
the background while training reads finished shards, and is reproducible.
"""

from __future__ import annotations

import argparse
import colorsys
import io as _io
import json
import math
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import cv2
import numpy as np

import stillwave
from stillwave.params import PARAM_SPECS, Params
from stillwave.io import atomic_write_text
from stillwave.provenance import git_label, sha256_bytes, sha256_file
from stillwave.render.camera import horizon_v

__all__ = [
    "Source",
    "collect_sources",
    "split_of",
    "procedural_sky",
    "sample_params",
    "sample_frame",
    "random_mask",
    "render_pair",
    "generate",
    "load_shard",
    "list_shards",
    "sample_water_color",
    "render_components_pair",
    "shade_components_np",
    "random_colors",
]

PATCH = 224
#: Fraction of source images held out (by source, never by patch).
HELDOUT_FRACTION = 0.15
#: Longest side at which source images are cached (the largest frame needs ~1500 px).
SOURCE_SIDE = 1600
#: Repository root (src/stillwave_train/reflect/dataset.py -> repo), for ../shared/photos.
REPO_ROOT = Path(__file__).resolve().parents[3]
WALLPAPER_DIRS = (Path("/usr/share/wallpapers"), Path("/usr/share/backgrounds"))
N_SKIES = 40
#: Fraction of pairs whose texture is a procedural sky (the rest: photos, which carry more detail).
SKY_FRACTION = 0.25
IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".webp")


# --- source images ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Source:
    """One source image: a file, or a procedural sky (``path`` None, ``seed`` set)."""

    key: str
    """canonical name used for the held-out split; the same picture from two places shares it"""
    path: str | None = None
    seed: int | None = None
    kind: str = "photo"


def _canonical(name: str) -> str:
    stem = Path(name).stem.lower()
    for prefix in ("plasma-", "lomiri-", "gnome-", "kodak-", "sklearn-", "skimage-"):
        if stem.startswith(prefix):
            stem = stem[len(prefix) :]
    return stem


def collect_sources(
    *,
    shared_photos: Path | None = None,
    wallpaper_dirs: Sequence[Path] = WALLPAPER_DIRS,
    n_skies: int = N_SKIES,
) -> list[Source]:
    """All source images available here, deduplicated by canonical name.

    ../shared/photos (development photos), wallpapers installed from Debian packages
    (plasma-workspace-wallpapers, gnome-backgrounds, lomiri-wallpapers-16.04: each wallpaper's
    largest image), and ``n_skies`` procedural skies. Any of them may be absent; the skies
    always exist, so a dataset can be generated on a bare machine.
    """
    found: dict[str, tuple[int, Source]] = {}

    def add(path: Path, key: str, kind: str) -> None:
        try:
            size = path.stat().st_size
        except OSError:
            return
        if key not in found or size > found[key][0]:
            found[key] = (size, Source(key=key, path=str(path), kind=kind))

    shared_photos = shared_photos if shared_photos is not None else REPO_ROOT.parent / "shared" / "photos"
    if shared_photos.is_dir():
        for p in sorted(shared_photos.iterdir()):
            if p.suffix.lower() in IMAGE_EXTS:
                add(p, _canonical(p.name), "shared")
    for d in wallpaper_dirs:
        if not d.is_dir():
            continue
        for p in sorted(d.rglob("*")):
            if p.suffix.lower() not in IMAGE_EXTS or "screenshot" in p.name:
                continue
            parts = p.parts
            if "contents" in parts:  # KDE layout NAME/contents/images[_dark]/WxH.ext
                i = parts.index("contents")
                key = _canonical(parts[i - 1]) + ("_dark" if "images_dark" in parts else "")
            else:
                key = _canonical(p.name)
            add(p, key, "wallpaper")
    out = [s for _, s in sorted(found.values(), key=lambda t: t[1].key)]
    out += [Source(key=f"sky-{i:03d}", seed=i, kind="sky") for i in range(n_skies)]
    return out


def split_of(key: str, heldout_fraction: float = HELDOUT_FRACTION) -> str:
    """'heldout' or 'train', a fixed function of the source's canonical name.

    Light and dark variants of one wallpaper (``_dark``, ``-d``/``-l``) share their split.
    """
    base = re.sub(r"(_dark|-d|-l)$", "", key)
    h = int(sha256_bytes(base.encode())[:8], 16) / 0xFFFFFFFF
    return "heldout" if h < heldout_fraction else "train"


def _fbm(rng: np.random.Generator, h: int, w: int, octaves: int = 6, base: int = 4) -> np.ndarray:
    """(h, w) float32 fractal noise in [0, 1] from upsampled random grids."""
    acc = np.zeros((h, w), np.float32)
    amp, tot = 1.0, 0.0
    for o in range(octaves):
        n = base * 2**o
        g = rng.random((n, max(2, int(n * w / h)))).astype(np.float32)
        acc += amp * cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC)
        tot += amp
        amp *= 0.55
    acc /= tot
    lo, hi = np.percentile(acc, 1), np.percentile(acc, 99)
    return np.clip((acc - lo) / max(hi - lo, 1e-6), 0, 1)


def procedural_sky(seed: int, h: int = 900, w: int = 1600) -> np.ndarray:
    """(h, w, 3) uint8 sRGB: a sky gradient with fractal clouds, a sun glow, and often a
    dark ragged skyline (trees, hills) at the bottom, like the upper half of a lake photo."""
    rng = np.random.default_rng(10_000 + seed)
    y = np.linspace(0, 1, h, dtype=np.float32)[:, None, None]
    hue = rng.uniform(0.52, 0.66) if rng.random() < 0.75 else rng.uniform(0.0, 0.12)  # blue day or dusk
    zen = np.array(colorsys.hsv_to_rgb(hue, rng.uniform(0.3, 0.8), rng.uniform(0.35, 0.9)), np.float32)
    hor = np.array(colorsys.hsv_to_rgb((hue + rng.uniform(-0.08, 0.08)) % 1, rng.uniform(0.05, 0.4), rng.uniform(0.7, 1.0)), np.float32)
    img = zen * (1 - y) ** rng.uniform(0.6, 2.0) + hor * (1 - (1 - y) ** rng.uniform(0.6, 2.0))
    img = np.broadcast_to(img, (h, w, 3)).copy()
    cover = rng.uniform(0.0, 0.9)
    clouds = _fbm(rng, h, w, base=int(rng.integers(2, 6)))
    c = np.clip((clouds - (1 - cover)) / 0.25, 0, 1)[..., None]
    cloud_col = np.array([1.0, 1.0, 1.0], np.float32) * rng.uniform(0.6, 1.0)
    img = img * (1 - c * 0.9) + cloud_col * c * 0.9
    if rng.random() < 0.5:  # sun glow
        sx, sy = rng.uniform(0, w), rng.uniform(0.2, 0.9) * h
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        d = np.sqrt((xx - sx) ** 2 + (yy - sy) ** 2) / (0.1 * w)
        img += np.array([1.0, 0.9, 0.7], np.float32)[None, None] * (np.exp(-d) * rng.uniform(0.2, 0.8))[..., None]
    if rng.random() < 0.8:  # skyline
        x = np.linspace(0, 1, w)
        prof = 0.0
        for o in range(6):
            f = 2 ** (o + 1)
            prof = prof + rng.uniform(0.2, 1.0) / f * np.sin(2 * np.pi * (f * x + rng.random()))
        top = h * (1 - rng.uniform(0.1, 0.45)) + prof * h * rng.uniform(0.1, 0.4)
        rows = np.arange(h)[:, None]
        land = (rows >= top[None, :]).astype(np.float32)[..., None]
        lcol = np.array(colorsys.hsv_to_rgb(rng.uniform(0.15, 0.4), rng.uniform(0.2, 0.7), rng.uniform(0.05, 0.35)), np.float32)
        tex = _fbm(rng, h, w, base=16)[..., None] * 0.3 + 0.85
        img = img * (1 - land) + lcol * tex * land
    img = np.clip(img + rng.normal(0, 0.006, img.shape).astype(np.float32), 0, 1)
    return np.round(img * 255).astype(np.uint8)


_SOURCE_CACHE: dict[str, np.ndarray] = {}


def load_source(src: Source, cache_dir: Path | None = None) -> np.ndarray:
    """(H, W, 3) uint8 sRGB, longest side at most SOURCE_SIDE (cached in memory and on disk)."""
    if src.key in _SOURCE_CACHE:
        return _SOURCE_CACHE[src.key]
    if src.path is None:
        img = procedural_sky(int(src.seed or 0))
    else:
        f = cache_dir / f"{src.key}.png" if cache_dir else None
        cached = cv2.imread(str(f), cv2.IMREAD_COLOR) if f is not None and f.is_file() else None
        if cached is not None:  # an unreadable cache file (cut by a kill before the atomic writes) is redone
            img = cv2.cvtColor(cached, cv2.COLOR_BGR2RGB)
        else:
            from stillwave.io import load_photo

            img = load_photo(src.path)
            s = SOURCE_SIDE / max(img.shape[:2])
            if s < 1:
                img = cv2.resize(img, (round(img.shape[1] * s), round(img.shape[0] * s)), interpolation=cv2.INTER_AREA)
            if f is not None:
                from stillwave.io import save_png

                f.parent.mkdir(parents=True, exist_ok=True)
                save_png(f, img)  # atomic: a kill leaves the old file or none, never half a PNG
    _SOURCE_CACHE[src.key] = img
    return img


# --- random parameters ---------------------------------------------------------------------------
def _sh_from_hemisphere(rng: np.random.Generator, n_points: int = 6) -> np.ndarray:
    """(4, 3) SH coefficients (Y00, Y1z, Y1x, Y1y; RGB) projected from random colours at random
    points of the upper hemisphere (supplemental): a smooth random sky light."""
    pts = rng.normal(size=(n_points, 3))
    pts[:, 1] = np.abs(pts[:, 1])  # y up
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    base_h = rng.uniform(0, 1)
    cols = np.array(
        [colorsys.hsv_to_rgb((base_h + rng.normal(0, 0.08)) % 1, rng.uniform(0, 0.6), rng.uniform(0.2, 1.0)) for _ in range(n_points)]
    )
    # Each point lights a Gaussian lobe; the lobe-weighted colour field is projected on the
    # basis by Monte Carlo over the upper hemisphere.
    d = rng.normal(size=(512, 3))
    d[:, 1] = np.abs(d[:, 1])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    wgt = np.exp((d @ pts.T - 1.0) / 0.3)
    field = (wgt @ cols) / np.maximum(wgt.sum(1, keepdims=True), 1e-9)
    y00 = 1.0 / math.sqrt(4 * math.pi)
    y1 = math.sqrt(3.0 / (4 * math.pi))
    basis = np.stack([np.full(len(d), y00), y1 * d[:, 2], y1 * d[:, 0], y1 * d[:, 1]], 1)
    sh = basis.T @ field * (2 * math.pi / len(d))
    return sh


#: Water-colour families of real lakes, rivers and seas (HSV boxes: hue in degrees, s, v) and
#: their weights. The supplemental's "blue-ish, not overly bright" box is the first; alone it
#: taught the network to push every photo's red up (docs/REFLECT.md).
WATER_COLOR_FAMILIES: tuple[tuple[str, float, tuple[float, float], tuple[float, float], tuple[float, float]], ...] = (
    ("blue", 0.25, (150.0, 240.0), (0.25, 0.85), (0.08, 0.55)),
    ("brown", 0.15, (15.0, 50.0), (0.25, 0.80), (0.10, 0.60)),
    ("green", 0.15, (60.0, 150.0), (0.20, 0.70), (0.10, 0.60)),
    ("grey", 0.20, (0.0, 360.0), (0.00, 0.15), (0.10, 0.90)),
    ("bright", 0.15, (0.0, 360.0), (0.00, 0.35), (0.55, 0.95)),
    ("sunset", 0.10, (0.0, 40.0), (0.30, 0.80), (0.30, 0.90)),
)


def sample_water_color(rng: np.random.Generator) -> tuple[float, float, float]:
    """A water colour (RGB in [0, 1]) from one of WATER_COLOR_FAMILIES: blue, brown, green,
    grey, bright overcast and sunset water, uniform in each family's HSV box."""
    w = np.array([f[1] for f in WATER_COLOR_FAMILIES])
    _, _, (h0, h1), (s0, s1), (v0, v1) = WATER_COLOR_FAMILIES[int(rng.choice(len(w), p=w / w.sum()))]
    return colorsys.hsv_to_rgb((rng.uniform(h0, h1) % 360.0) / 360.0, rng.uniform(s0, s1), rng.uniform(v0, v1))


def random_colors(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(water colour (3,), SH (4, 3)): the colours of one pair, drawn again at training time
    from realistic water (sample_water_color) and a random hemisphere sky (sample_params' SH)."""
    sh = _sh_from_hemisphere(rng) * rng.uniform(0.8, 2.2)
    sh[0] = np.clip(sh[0], 0.0, 2.0)
    sh[1:] = np.clip(sh[1:], -1.0, 1.0)
    return np.asarray(sample_water_color(rng), np.float64), sh


def sample_params(rng: np.random.Generator) -> Params:
    """Random parameters within the valid ranges (supplemental).

    Wind speed is drawn log-uniformly (still within [1.5, 30] m/s) so calm, mirror-like water,
    where the texture must stay sharp, is as common as rough water. Water colour: uniform in a
    blue-ish HSV box; SH: random hemisphere colours, clipped to the parameters' ranges.
    """
    u = rng.random(len(PARAM_SPECS))
    p = Params.from_unit(u)
    ws = math.exp(rng.uniform(math.log(1.5), math.log(30.0)))
    oc = colorsys.hsv_to_rgb(rng.uniform(150, 240) / 360, rng.uniform(0.25, 0.85), rng.uniform(0.08, 0.55))
    sh = _sh_from_hemisphere(rng) * rng.uniform(0.8, 2.2)  # the hemisphere projection alone is dim
    sh[0] = np.clip(sh[0], 0.0, 2.0)
    sh[1:] = np.clip(sh[1:], -1.0, 1.0)
    return p.replace(windspeed=ws, choppiness=float(rng.uniform(0.0, 3.0))).with_colors(oc, sh)


@dataclass(frozen=True)
class Frame:
    """One synthetic scene: full-frame arrays and the patch window."""

    photo: np.ndarray
    """(H, W, 3) uint8: the scene (the texture flipped back)"""
    mask: np.ndarray
    """(H, W) uint8: 0 above the straight water boundary, 255 below"""
    texture: np.ndarray
    """(H, W, 3) uint8: the natural image flipped upside down"""
    params: Params
    window: tuple[float, float, float, float]
    """(x0, y0, x1, y1) normalised, y down; covers PATCH×PATCH output pixels"""
    boundary_v: float
    t: float


def sample_frame(rng: np.random.Generator, source_img: np.ndarray) -> Frame:
    """Random parameters, camera, boundary, window and texture for one pair."""
    aspect = float(rng.uniform(1.2, 1.8))  # W / H of the full frame
    for _ in range(200):
        params = sample_params(rng)
        ww = float(rng.uniform(0.15, 0.42))
        wh = ww * aspect
        vh = horizon_v(params)
        top = max(vh, 0.0) + 0.04  # keep the boundary a little below the horizon
        if top + wh <= 0.99:
            break
    else:  # fall back to a camera looking down, where all of the frame is water
        params = params.replace(angle=60.0)
        vh, top = horizon_v(params), max(horizon_v(params), 0.0) + 0.04
        ww = min(ww, (0.99 - top) / aspect)
        wh = ww * aspect
    vb = float(rng.uniform(top, 0.99 - wh))  # straight boundary, at a random distance above the patch
    y0 = float(rng.uniform(vb, 0.99 - wh))
    x0 = float(rng.uniform(0.0, 1.0 - ww))
    window = (x0, y0, x0 + ww, y0 + wh)
    # Frame arrays at the patch's resolution, so the texture under the window is not blurred.
    fw = int(math.ceil(PATCH / ww))
    fh = int(math.ceil(fw / aspect))
    sh_, sw_ = source_img.shape[:2]
    cs = float(rng.uniform(0.5, 1.0))  # crop a random part of the source, with the frame's aspect
    cw = min(sw_, int(sh_ * aspect)) * cs
    ch = cw / aspect
    cx = rng.uniform(0, sw_ - cw)
    cy = rng.uniform(0, sh_ - ch)
    if cw > fw:  # shrinking: area filter on the (integer) crop
        crop = source_img[int(cy) : int(cy + ch), int(cx) : int(cx + cw)]
        scene = cv2.resize(crop, (fw, fh), interpolation=cv2.INTER_AREA)
    else:  # enlarging: cubic, sub-pixel exact
        M = np.array([[fw / cw, 0, -cx * fw / cw], [0, fh / ch, -cy * fh / ch]], np.float64)
        scene = cv2.warpAffine(source_img, M, (fw, fh), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    if rng.random() < 0.5:
        scene = scene[:, ::-1]
    scene = np.ascontiguousarray(scene)
    texture = np.ascontiguousarray(scene[::-1])
    mask = np.zeros((fh, fw), np.uint8)
    mask[int(round(vb * fh)) :] = 255
    t = float(rng.uniform(0.0, 8.0))
    return Frame(photo=scene, mask=mask, texture=texture, params=params, window=window, boundary_v=vb, t=t)


def texture_patch(frame: Frame) -> np.ndarray:
    """(PATCH, PATCH, 3) uint8: the ground truth, the texture resampled over the window."""
    fh, fw = frame.mask.shape
    x0, y0, x1, y1 = frame.window
    # Pixel centres of the output, mapped into the frame (same convention as the renderer).
    sx = (x1 - x0) * fw / PATCH
    sy = (y1 - y0) * fh / PATCH
    M = np.array([[sx, 0, x0 * fw + 0.5 * sx - 0.5], [0, sy, y0 * fh + 0.5 * sy - 0.5]], np.float64)
    return cv2.warpAffine(frame.texture, M, (PATCH, PATCH), flags=cv2.INTER_AREA | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REFLECT)


Renderer = Callable[[Frame, int], np.ndarray]


def render_with_stillwave(frame: Frame, seed: int) -> np.ndarray:
    """(PATCH, PATCH, 3) uint8: the water patch rendered by our offline renderer."""
    from stillwave.render import RenderSettings, SceneImages, render_frame

    images = SceneImages.from_arrays(frame.photo, frame.mask, frame.texture)
    settings = RenderSettings(seed=int(seed))
    return render_frame(images, frame.params, frame.t, size=(PATCH, PATCH), window=frame.window, settings=settings)


def render_pair(rng: np.random.Generator, source_img: np.ndarray, renderer: Renderer | None = None) -> tuple[np.ndarray, np.ndarray, Frame]:
    """(rendered patch, texture patch, frame), both (PATCH, PATCH, 3) uint8."""
    frame = sample_frame(rng, source_img)
    renderer = renderer or render_with_stillwave
    img = renderer(frame, int(rng.integers(0, 2**31 - 1)))
    return np.asarray(img, np.uint8), texture_patch(frame), frame


#: Components kept per pixel of a shard (v2): the texture at the reflected ray (uint8, 3), and
#: float16 SH basis Y1x..Y1z at the reflected ray plus Fresnel (4); Y00 is a constant.
AUX_CHANNELS = 4


def render_components_pair(
    rng: np.random.Generator, source_img: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, Frame]:
    """(T (224, 224, 3) uint8, aux (224, 224, 4) float16, texture patch uint8, frame).

    The renderer's shading inputs instead of a finished image: the water colour and SH enter
    the shading only through ``(0.8 T + 0.2 SH(r)) * (F + (1 - F) oc)``, so one render gives
    many pairs with different colours (:func:`shade_components_np`, at training time).
    """
    from stillwave.render import RenderSettings, SceneImages, components_array
    from stillwave.render.layout import COMP_FRESNEL, COMP_SH, COMP_TEX

    frame = sample_frame(rng, source_img)
    images = SceneImages.from_arrays(frame.photo, frame.mask, frame.texture)
    seed = int(rng.integers(0, 2**31 - 1))
    c = components_array(images, [frame.params], frame.t, size=(PATCH, PATCH), window=frame.window, settings=RenderSettings(seed=seed))[0]
    t8 = np.clip(np.rint(c[..., COMP_TEX : COMP_TEX + 3] * 255.0), 0, 255).astype(np.uint8)
    aux = np.concatenate([c[..., COMP_SH + 1 : COMP_SH + 4], c[..., COMP_FRESNEL : COMP_FRESNEL + 1]], -1).astype(np.float16)
    return t8, aux, texture_patch(frame), frame


def shade_components_np(t8: np.ndarray, aux: np.ndarray, oc: np.ndarray, sh: np.ndarray) -> np.ndarray:
    """(..., H, W, 3) float32 in [0, 1]: the renderer's shading (render/shading.py, all water)
    of stored components with water colour oc (3,) and SH (4, 3)."""
    from stillwave.render.shading import REFLECT_SH_WEIGHT, REFLECT_TEXTURE_WEIGHT, SH_C0

    a = aux.astype(np.float32)
    shv = SH_C0 * sh[0] + a[..., 0:1] * sh[1] + a[..., 1:2] * sh[2] + a[..., 2:3] * sh[3]
    refl = REFLECT_TEXTURE_WEIGHT * (t8.astype(np.float32) / 255.0) + REFLECT_SH_WEIGHT * shv
    f = a[..., 3:4]
    return np.clip(refl * (f + (1.0 - f) * np.asarray(oc, np.float32)), 0.0, 1.0).astype(np.float32)


# --- training masks ------------------------------------------------------------------------------
def random_mask(rng: np.random.Generator, size: int = PATCH) -> np.ndarray:
    """(size, size) float32 in [0, 1], 1 = water: random shapes or their inverse (the paper draws
    COCO object masks and their inverses), soft-edged; a quarter are all water, as most patches
    of a photo are."""
    r = rng.random()
    if r < 0.25:
        return np.ones((size, size), np.float32)
    m = np.zeros((size, size), np.uint8)
    kind = rng.integers(0, 4)
    if kind == 0:  # ellipses and polygons (objects: boats, rocks, people)
        for _ in range(int(rng.integers(1, 5))):
            if rng.random() < 0.5:
                c = tuple(int(v) for v in rng.integers(0, size, 2))
                ax = tuple(int(v) for v in rng.integers(size // 16, size // 2, 2))
                cv2.ellipse(m, c, ax, float(rng.uniform(0, 180)), 0, 360, 255, -1)
            else:
                n = int(rng.integers(3, 9))
                c = rng.uniform(0, size, 2)
                rad = rng.uniform(size / 10, size / 2.2)
                ang = np.sort(rng.uniform(0, 2 * np.pi, n))
                rr = rad * rng.uniform(0.4, 1.0, n)
                pts = np.stack([c[0] + rr * np.cos(ang), c[1] + rr * np.sin(ang)], 1).astype(np.int32)
                cv2.fillPoly(m, [pts], 255)
    elif kind == 1:  # a shoreline: non-water above a wavy edge
        x = np.arange(size)
        edge = rng.uniform(0.1, 0.8) * size + sum(
            rng.uniform(0, size / (8 * f)) * np.sin(2 * np.pi * (f * x / size + rng.random())) for f in (1, 2, 4, 8, 16)
        )
        m[np.arange(size)[:, None] < edge[None, :]] = 255
    elif kind == 2:  # blobs: thresholded smooth noise
        g = rng.random((int(rng.integers(3, 9)),) * 2).astype(np.float32)
        g = cv2.resize(g, (size, size), interpolation=cv2.INTER_CUBIC)
        m[g > np.quantile(g, rng.uniform(0.3, 0.8))] = 255
    else:  # thin structures: poles, piers, branches
        for _ in range(int(rng.integers(1, 6))):
            p1 = tuple(int(v) for v in rng.integers(0, size, 2))
            p2 = tuple(int(v) for v in rng.integers(0, size, 2))
            cv2.line(m, p1, p2, 255, int(rng.integers(2, 24)))
    water = m == 0 if rng.random() < 0.5 else m > 0  # a shape or its inverse is the water
    out = water.astype(np.float32)
    if rng.random() < 0.7:
        out = cv2.GaussianBlur(out, (0, 0), float(rng.uniform(0.5, 2.5)))
    if out.max() < 0.5:  # no water left at all: invert
        out = 1.0 - out
    return np.clip(out, 0.0, 1.0, out=out)


# --- shards --------------------------------------------------------------------------------------
def _shard_rng(seed: int, split: str, index: int) -> np.random.Generator:
    return np.random.default_rng([seed, 0 if split == "train" else 1, index])


def write_shard(path: Path, inputs: np.ndarray, targets: np.ndarray, meta: list[dict], **extra: np.ndarray) -> None:
    from stillwave.io import atomic_write_bytes

    buf = _io.BytesIO()
    np.savez(buf, input=inputs, target=targets, meta=np.array(json.dumps(meta)), **extra)
    atomic_write_bytes(path, buf.getvalue())


def load_components(path: str | Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(T (N, 224, 224, 3) uint8, aux (N, 224, 224, 4) float16) of a shard written with
    ``components=True``, or None for a shard of finished images only."""
    with np.load(path, allow_pickle=False) as z:
        if "tcomp" not in z.files:
            return None
        return z["tcomp"], z["aux"]


def load_shard(path: str | Path) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """(inputs (N, 224, 224, 3) uint8, targets (N, 224, 224, 3) uint8, per-pair metadata)."""
    with np.load(path, allow_pickle=False) as z:
        return z["input"], z["target"], json.loads(str(z["meta"]))


def list_shards(root: str | Path, split: str) -> list[Path]:
    d = Path(root) / split
    return sorted(d.glob("shard-*.npz")) if d.is_dir() else []


def generate(
    root: str | Path,
    *,
    split: str = "train",
    n_shards: int = 10,
    shard_size: int = 32,
    seed: int = 0,
    sources: Sequence[Source] | None = None,
    renderer: Renderer | None = None,
    log: Callable[[str], None] | None = print,
    components: bool = False,
) -> list[Path]:
    """Write shards ``root/split/shard-00000.npz`` ...; existing shards are kept (resumable).

    With ``components`` each pair also keeps the renderer's shading inputs (``tcomp``, ``aux``:
    :func:`render_components_pair`), and its colours are drawn from realistic water
    (:func:`random_colors`); ``input`` is those components shaded with them.
    """
    root = Path(root)
    (root / split).mkdir(parents=True, exist_ok=True)
    sources = list(sources) if sources is not None else collect_sources()
    pool = [s for s in sources if split_of(s.key) == split]
    if not pool:
        raise ValueError(f"no source image falls in split {split!r}")
    skies = [s for s in pool if s.kind == "sky"]
    photos = [s for s in pool if s.kind != "sky"] or skies
    cache = root / "sources"
    written = []
    for i in range(n_shards):
        path = root / split / f"shard-{i:05d}.npz"
        if path.is_file():
            written.append(path)
            continue
        rng = _shard_rng(seed, split, i)
        t0 = time.perf_counter()
        ins, tgs, meta, tcs, auxs = [], [], [], [], []
        for _ in range(shard_size):
            group = skies if (skies and rng.random() < SKY_FRACTION) else photos
            src = group[int(rng.integers(0, len(group)))]
            img = load_source(src, cache)
            if components:
                t8, aux, y, fr = render_components_pair(rng, img)
                oc, sh = random_colors(rng)
                fr = Frame(**{**fr.__dict__, "params": fr.params.with_colors(oc, sh)})
                x = np.clip(np.rint(shade_components_np(t8, aux, oc, sh) * 255.0), 0, 255).astype(np.uint8)
                tcs.append(t8)
                auxs.append(aux)
            else:
                x, y, fr = render_pair(rng, img, renderer)
            ins.append(x)
            tgs.append(y)
            meta.append({"source": src.key, "params": fr.params.to_dict(), "window": fr.window, "boundary_v": fr.boundary_v, "t": fr.t})
        extra = {"tcomp": np.stack(tcs), "aux": np.stack(auxs)} if components else {}
        write_shard(path, np.stack(ins), np.stack(tgs), meta, **extra)
        written.append(path)
        if log:
            log(f"{split} shard {i + 1}/{n_shards}: {shard_size} pairs in {time.perf_counter() - t0:.1f} s -> {path}")
    return written


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m stillwave_train.reflect.dataset", description=__doc__.split("\n\n")[0])
    ap.add_argument("root", type=Path, help="dataset folder (e.g. data/reflect)")
    ap.add_argument("--train-shards", type=int, default=100)
    ap.add_argument("--heldout-shards", type=int, default=8)
    ap.add_argument("--shard-size", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--heldout-first", action="store_true", help="write the held-out shards before the training shards")
    ap.add_argument(
        "--components", action="store_true",
        help="keep the renderer's shading inputs so training draws new water colours per sample (realistic water colours)",
    )
    ap.add_argument("--extra-sources", type=Path, action="append", default=[], help="another folder of source images (repeatable)")
    args = ap.parse_args(argv)
    sources = collect_sources(wallpaper_dirs=tuple(WALLPAPER_DIRS) + tuple(args.extra_sources))
    n_held = sum(split_of(s.key) == "heldout" for s in sources)
    print(f"{len(sources)} source images ({n_held} held out): " + ", ".join(f"{s.kind}:{s.key}" for s in sources[:8]) + " ...", flush=True)
    (args.root).mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.root / "sources.json",
                      json.dumps([{"key": s.key, "path": s.path, "kind": s.kind, "split": split_of(s.key)} for s in sources], indent=1))
    render_dir = Path(stillwave.__file__).resolve().parent / "render"
    manifest = {
        "command": "python -m stillwave_train.reflect.dataset " + " ".join(sys.argv[1:] if argv is None else argv),
        "seed": args.seed,
        "shard_size": args.shard_size,
        "renderer_sha256": {p.name: sha256_file(p) for p in sorted(render_dir.glob("*.py"))},
        "commit": git_label("src/stillwave/render", cwd=REPO_ROOT),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    atomic_write_text(args.root / "manifest.json", json.dumps(manifest, indent=1))
    order = [("heldout", args.heldout_shards), ("train", args.train_shards)]
    if not args.heldout_first:
        order = order[::-1]
    logf = lambda m: print(m, flush=True)  # noqa: E731
    for split, n in order:
        generate(args.root, split=split, n_shards=n, shard_size=args.shard_size, seed=args.seed, sources=sources, log=logf, components=args.components)
    return 0


if __name__ == "__main__":
    sys.exit(main())
