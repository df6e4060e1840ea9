"""Frames and their components: the renderer's front for callers (the package façade re-exports it).

The offline water renderer (paper §5): spectrum -> surface (FFT) -> camera rays -> reflection
march -> shading -> composite. Conventions and API: docs/RENDERER.md.

    images = SceneImages.from_arrays(photo, mask, reflection)
    frame = render_frame(images, params, t, size=(w, h))
    frames = render_batch(images, [p1, p2, ...], t, size=(256, 256), window=crop)
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..masks import is_water
from ..params import Params
from .camera import Camera, march_map, wall_footings
from .balls import Ball, balls_array, check_balls_on_water
from .kernel import (
    FRESNEL_MODES, FrameBatch, SceneArrays, ShadeOptions, Surfaces, ball_states, row_stride, sample_backdrop,
    shade_components, shade_frames, wall_reach,
)
from .layout import BALL_SIZE, COMP_ALPHA, COMP_FRESNEL, N_COMPONENTS, PHOTO, SH, TEX, pyramid_layout
from .ocean import SurfacePyramid, fields_and_mips_batch, ocean_fields, packed_spectra_batch
from .shading import REFLECT_SH_WEIGHT, REFLECT_TEXTURE_WEIGHT
from .spectrum import SPECTRA

__all__ = [
    "SceneImages",
    "RenderSettings",
    "Components",
    "render_components_batch",
    "components_array",
    "shade_batch",
    "render_frame",
    "render_batch",
    "render_windows",
    "render_components",
    "water_coverage",
    "Camera",
    "SurfacePyramid",
]

FULL_WINDOW = (0.0, 0.0, 1.0, 1.0)


@dataclass(frozen=True)
class RenderSettings:
    """How to render (not what): none of these is a parameter of the scene."""

    grid: int = 512
    """FFT grid per side (power of two). 256 is plenty for 256x256 search frames."""
    spectrum: str = "elfouhaily"
    """'elfouhaily' (the authors' demo) or 'phillips' (Tessendorf 2001)."""
    seed: int = 0
    """Seed of the wave phases."""
    loop_seconds: float = 8.0
    """Period T of the exact loop: every angular frequency is a multiple of 2*pi/T."""
    march_steps: int = 32
    """Screen-space steps of the reflection march."""
    fresnel: str = "dielectric"
    """'dielectric' (exact, n = 1.333) or 'schlick' (F0 = 0.02, the demo's)."""
    lod_bias: float = 0.0
    """Added to each pixel's mip level; > 0 smooths the water further."""
    amplitude: float = 1.0
    """Scale of the wave heights; 0 gives a flat mirror (for tests and stills of calm water)."""

    def __post_init__(self) -> None:
        if self.grid < 8 or self.grid & (self.grid - 1):
            raise ValueError(f"grid must be a power of two >= 8, got {self.grid}")
        if self.spectrum not in SPECTRA:
            raise ValueError(f"spectrum must be one of {sorted(SPECTRA)}, got {self.spectrum!r}")
        if self.fresnel not in FRESNEL_MODES:
            raise ValueError(f"fresnel must be one of {sorted(FRESNEL_MODES)}, got {self.fresnel!r}")
        if not self.loop_seconds > 0:
            raise ValueError("loop_seconds must be positive")
        if not self.amplitude >= 0:
            raise ValueError("amplitude must be >= 0")
        if self.march_steps < 1:
            raise ValueError("march_steps must be at least 1")


@dataclass(frozen=True)
class SceneImages:
    """The full frame's images, all the same size (any resolution; aspect = W / H is the camera's).

    photo:      (H, W, 3) uint8 sRGB
    mask:       (H, W) uint8, 255 = water (the water layer's opacity)
    reflection: (H, W, 3) uint8 sRGB reflection texture
    march:      (H, W) float32 map the reflection march reads (camera.march_map): on water the
                distance in pixels to the nearest non-water pixel, so the march can skip open
                water exactly; elsewhere the wall proxy's footing (camera.boundary_map), negated
    footings:   (K, 2) float64, the march map's distinct (column, footing) pairs
                (camera.wall_footings): how far the walls can stand, per camera
    """

    photo: np.ndarray
    mask: np.ndarray
    reflection: np.ndarray
    march: np.ndarray = field(repr=False)
    footings: np.ndarray = field(repr=False)
    _backdrops: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_arrays(cls, photo: np.ndarray, mask: np.ndarray, reflection: np.ndarray | None = None) -> "SceneImages":
        photo = _check_rgb(photo, "photo")
        if mask.ndim != 2 or mask.dtype != np.uint8:
            raise ValueError(f"mask must be (H, W) uint8, got {mask.shape} {mask.dtype}")
        if mask.shape != photo.shape[:2]:
            raise ValueError(f"mask is {mask.shape[::-1]} but the photo is {photo.shape[1::-1]}")
        refl = photo if reflection is None else _check_rgb(reflection, "reflection")
        if refl.shape != photo.shape:
            raise ValueError(f"reflection is {refl.shape[1::-1]} but the photo is {photo.shape[1::-1]}")
        mask = np.ascontiguousarray(mask)
        march = march_map(mask)
        return cls(photo=photo, mask=mask, reflection=refl, march=march, footings=wall_footings(march))

    @property
    def aspect(self) -> float:
        return self.photo.shape[1] / self.photo.shape[0]

    @property
    def size(self) -> tuple[int, int]:
        return self.photo.shape[1], self.photo.shape[0]

    def resized(self, width: int, height: int) -> "SceneImages":
        """The same frame at another resolution (area filter for shrinking)."""
        import cv2

        if (width, height) == self.size:
            return self
        interp = cv2.INTER_AREA if width < self.size[0] else cv2.INTER_LINEAR
        photo = cv2.resize(self.photo, (width, height), interpolation=interp)
        mask = cv2.resize(self.mask, (width, height), interpolation=interp)
        refl = cv2.resize(self.reflection, (width, height), interpolation=interp)
        return SceneImages.from_arrays(photo, mask, refl)


def _check_rgb(a: np.ndarray, what: str) -> np.ndarray:
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ValueError(f"{what} must be (H, W, 3) uint8, got {a.shape} {a.dtype}")
    return np.ascontiguousarray(a)


@dataclass(frozen=True)
class Components:
    """Per-pixel shading inputs, so that the colours can be solved linearly (all float32).

    tex (h, w, 3) texture sample T in [0, 1]; sh_basis (h, w, 4) Y00, Y1(z), Y1(x), Y1(y) at r;
    fresnel (h, w) F; alpha (h, w) water opacity; photo (h, w, 3) in [0, 1].
    Image = alpha * clip((0.8 T + 0.2 sh_basis . sh) * (F + (1 - F) oc)) + (1 - alpha) * photo.
    """

    tex: np.ndarray
    sh_basis: np.ndarray
    fresnel: np.ndarray
    alpha: np.ndarray
    photo: np.ndarray

    def shade(self, params: Params) -> np.ndarray:
        """(h, w, 3) float32 image in [0, 1] for these components and the colours of ``params``."""
        sh = params.sh.astype(np.float32)
        oc = params.water_color.astype(np.float32)
        refl = REFLECT_TEXTURE_WEIGHT * self.tex + REFLECT_SH_WEIGHT * (self.sh_basis @ sh)
        f = self.fresnel[..., None]
        col = np.clip(refl * (f + (1.0 - f) * oc), 0.0, 1.0)
        a = self.alpha[..., None]
        return a * col + (1.0 - a) * self.photo


_WORKSPACE = threading.local()


def single_threaded_renders() -> None:
    """From now on this thread renders on one core: numba's parallel kernels and the FFT use one
    thread here (for frames rendered side by side, one per thread: video.parallel_frames)."""
    import numba

    numba.set_num_threads(1)
    _WORKSPACE.fft_workers = 1


def scratch(name: str, shape: tuple, dtype) -> np.ndarray:
    """A per-thread scratch array kept between calls (the last shape of each name only).

    The spectra and the pyramid of a 64-candidate batch are ~60 MB; allocated afresh on every
    call they were page-faulted (and zeroed by the kernel) on every call. For buffers that never
    outlive the call that fills them (fit.energy.Energy.render_solved uses one too): nothing
    returned to a caller may live in one."""
    cache = getattr(_WORKSPACE, "arrays", None)
    if cache is None:
        cache = _WORKSPACE.arrays = {}
    a = cache.get(name)
    if a is None or a.shape != shape or a.dtype != dtype:
        a = cache[name] = np.empty(shape, dtype=dtype)
    return a


def _prepare(params_list: Sequence[Params], t: float | Sequence[float], images: SceneImages, settings: RenderSettings,
             balls: Sequence[Ball] = ()):
    b = len(params_list)
    times = np.broadcast_to(np.asarray(t, dtype=np.float64), (b,))
    grid = settings.grid
    nlev, offsets, total = pyramid_layout(grid)
    # identical wave states (wind, patch, time) share one FFT; choppiness only changes the pyramid
    states = [(p.patch_size, p.windspeed, p.winddir, float(times[i])) for i, p in enumerate(params_list)]
    uniq = list(dict.fromkeys(states))
    index = {s: i for i, s in enumerate(uniq)}
    sp = packed_spectra_batch(
        grid, uniq, settings.spectrum, settings.seed, settings.loop_seconds,
        out=scratch("spectra", (len(uniq), 4, grid, grid), np.complex64),
    )
    if settings.amplitude != 1.0:
        sp *= np.float32(settings.amplitude)
    fields = ocean_fields(sp, workers=getattr(_WORKSPACE, "fft_workers", -1), overwrite=True)
    keys = np.array([index[s] for s in states], dtype=np.int64)
    lams = np.array([p.choppiness for p in params_list], dtype=np.float64)
    pyr = scratch("pyramid", (b, total), np.float32)
    fields_and_mips_batch(fields, keys, lams, grid, nlev, offsets, pyr)
    cams = np.stack([Camera.from_params(p, images.aspect).packed() for p in params_list])
    reach = np.empty(b, dtype=np.float64)
    wall_reach(cams, images.footings, images.march.shape[1], reach)
    patches = np.array([p.patch_size for p in params_list], dtype=np.float64)
    shc = np.stack([p.sh for p in params_list])
    ocs = np.stack([p.water_color for p in params_list])
    states = np.zeros((b, len(balls), BALL_SIZE))
    if len(balls):
        inp = balls_array(balls, [Camera.from_params(p, images.aspect) for p in params_list])
        ball_states(inp, pyr, offsets, grid, patches, lams, states)
    return FrameBatch(cams, reach, shc, ocs, states), Surfaces(pyr, offsets, nlev, grid, patches, lams)


def _backdrop(images: SceneImages, window: Sequence[float], w: int, h: int) -> np.ndarray:
    """The photo and opacity resampled to the output (camera-independent: cached per images,
    so the frames of a video and the candidates of a search compute it once)."""
    key = (tuple(float(x) for x in window), w, h)
    out = images._backdrops.get(key)
    if out is None:
        out = np.empty((h, w, 4), dtype=np.float32)
        sample_backdrop(_window(window), images.photo, images.mask, out)
        # a few entries: a video's one frame size, a fit's crop and its fine-detail windows
        if len(images._backdrops) >= 8:
            images._backdrops.pop(next(iter(images._backdrops)))
        images._backdrops[key] = out
    return out


def _window(window: Sequence[float]) -> np.ndarray:
    w = np.asarray(window, dtype=np.float64)
    if w.shape != (4,) or not (w[2] > w[0] and w[3] > w[1]):
        raise ValueError(f"window must be (x0, y0, x1, y1) with x1 > x0 and y1 > y0, got {window}")
    return w


def _size(size: tuple[int, int] | None, images: SceneImages) -> tuple[int, int]:
    if size is None:
        return images.size
    w, h = int(size[0]), int(size[1])
    if w < 1 or h < 1:
        raise ValueError(f"size must be positive, got {size}")
    return w, h


def _shade(images, params_list, t, window, settings, frames, comps, balls=()) -> None:
    """One shade_frames call over all sets: the (B, h, w, 3) uint8 frames, or (frames None) the
    (B, h, w, N_COMPONENTS) float32 components (without balls)."""
    h, w = (frames if frames is not None else comps).shape[1:3]
    batch, surfaces = _prepare(params_list, t, images, settings, balls)
    mode = 0 if frames is not None else 1
    if frames is None:
        frames = np.empty((1, 1, 1, 3), dtype=np.uint8)
    if comps is None:
        comps = np.empty((1, 1, 1, N_COMPONENTS), dtype=np.float32)
    scene = SceneArrays(_window(window), images.march, images.reflection, _backdrop(images, window, w, h))
    opts = ShadeOptions(settings.march_steps, FRESNEL_MODES[settings.fresnel], float(settings.lod_bias), mode, row_stride(h))
    shade_frames(batch, surfaces, scene, opts, frames, comps)


def render_batch(
    images: SceneImages,
    params_list: Sequence[Params],
    t: float | Sequence[float] = 0.0,
    *,
    size: tuple[int, int] | None = (256, 256),
    window: Sequence[float] = FULL_WINDOW,
    settings: RenderSettings = RenderSettings(grid=256),
    balls: Sequence[Ball] = (),
) -> np.ndarray:
    """(B, h, w, 3) uint8 sRGB frames, one per parameter set (t may be one time or one per set).
    ``balls``: beach balls floating on the water (render.balls.Ball; InputError for one placed
    off the water)."""
    if len(params_list) == 0:
        raise ValueError("render_batch needs at least one parameter set")
    balls = tuple(balls)
    if balls:
        check_balls_on_water(balls, images.mask)
    w, h = _size(size, images)
    out = np.empty((len(params_list), h, w, 3), dtype=np.uint8)
    _shade(images, params_list, t, window, settings, out, None, balls)
    return out


def render_windows(
    images: SceneImages,
    params_list: Sequence[Params],
    t: float | Sequence[float] = 0.0,
    *,
    windows: Sequence[Sequence[float]],
    size: tuple[int, int] = (64, 64),
    settings: RenderSettings = RenderSettings(),
) -> np.ndarray:
    """(n_windows, B, h, w, 3) uint8: each parameter set rendered over each window, the waves
    computed once for all windows (one spectrum and FFT per wave state instead of one per window):
    the same pixels as one render_batch call per window."""
    if len(params_list) == 0:
        raise ValueError("render_windows needs at least one parameter set")
    if len(windows) == 0:
        raise ValueError("render_windows needs at least one window")
    w, h = _size(size, images)
    batch, surfaces = _prepare(params_list, t, images, settings)
    out = np.empty((len(windows), len(params_list), h, w, 3), dtype=np.uint8)
    comps = np.empty((1, 1, 1, N_COMPONENTS), dtype=np.float32)
    opts = ShadeOptions(settings.march_steps, FRESNEL_MODES[settings.fresnel], float(settings.lod_bias), 0, row_stride(h))
    for k, win in enumerate(windows):
        scene = SceneArrays(_window(win), images.march, images.reflection, _backdrop(images, win, w, h))
        shade_frames(batch, surfaces, scene, opts, out[k], comps)
    return out


def render_frame(
    images: SceneImages,
    params: Params,
    t: float = 0.0,
    *,
    size: tuple[int, int] | None = None,
    window: Sequence[float] = FULL_WINDOW,
    settings: RenderSettings = RenderSettings(),
    balls: Sequence[Ball] = (),
) -> np.ndarray:
    """(h, w, 3) uint8 sRGB frame at time t (seconds); size defaults to the images' own."""
    return render_batch(images, [params], t, size=_size(size, images), window=window, settings=settings,
                        balls=balls)[0]


def render_components(
    images: SceneImages,
    params: Params,
    t: float = 0.0,
    *,
    size: tuple[int, int] | None = (256, 256),
    window: Sequence[float] = FULL_WINDOW,
    settings: RenderSettings = RenderSettings(grid=256),
) -> Components:
    """The shading inputs of one frame (see :class:`Components`)."""
    return render_components_batch(images, [params], t, size=size, window=window, settings=settings)[0]


def render_components_batch(
    images: SceneImages,
    params_list: Sequence[Params],
    t: float | Sequence[float] = 0.0,
    *,
    size: tuple[int, int] | None = (256, 256),
    window: Sequence[float] = FULL_WINDOW,
    settings: RenderSettings = RenderSettings(grid=256),
) -> list[Components]:
    """render_components of many parameter sets in one kernel call (one parallel region and one
    batched spectrum/FFT for all, as render_batch). Memory: 48 bytes per pixel per set."""
    comps = components_array(images, params_list, t, size=size, window=window, settings=settings)
    return [
        Components(tex=c[..., TEX], sh_basis=c[..., SH], fresnel=c[..., COMP_FRESNEL], alpha=c[..., COMP_ALPHA], photo=c[..., PHOTO])
        for c in comps
    ]


def components_array(
    images: SceneImages,
    params_list: Sequence[Params],
    t: float | Sequence[float] = 0.0,
    *,
    size: tuple[int, int] | None = (256, 256),
    window: Sequence[float] = FULL_WINDOW,
    settings: RenderSettings = RenderSettings(grid=256),
    out: np.ndarray | None = None,
) -> np.ndarray:
    """(B, h, w, N_COMPONENTS) float32: render_components_batch's data in one array (channels:
    layout.COMP_*; T, Y, F, alpha, photo), for color_stats_batch and shade_components. ``out``: an array of that
    shape to write into (a caller that renders many batches saves the page faults of a fresh one)."""
    if len(params_list) == 0:
        raise ValueError("render_components_batch needs at least one parameter set")
    w, h = _size(size, images)
    shape = (len(params_list), h, w, N_COMPONENTS)
    if out is not None and (out.shape != shape or out.dtype != np.float32 or not out.flags.c_contiguous):
        raise ValueError(f"out must be a C-contiguous {shape} float32 array, got {out.shape} {out.dtype}")
    comps = np.empty(shape, dtype=np.float32) if out is None else out
    _shade(images, params_list, t, window, settings, None, comps)
    return comps


def shade_batch(comps: np.ndarray, params_list: Sequence[Params]) -> np.ndarray:
    """(B, h, w, 3) uint8: each frame of a components_array shaded with its set's colours (the
    same image as np.rint(Components.shade(p) * 255), up to float rounding)."""
    if len(params_list) != comps.shape[0]:
        raise ValueError(f"{comps.shape[0]} frames of components but {len(params_list)} parameter sets")
    out = np.empty(comps.shape[:3] + (3,), dtype=np.uint8)
    ocs = np.stack([p.water_color for p in params_list]).astype(np.float64)
    shs = np.stack([p.sh for p in params_list]).astype(np.float64)
    shade_components(comps, ocs, shs, out)
    return out


def water_coverage(images: SceneImages, params: Params, window: Sequence[float] = FULL_WINDOW) -> float:
    """Fraction of the window's water pixels (masks.is_water) that this camera shows as water.

    A pixel whose ray points above the horizon (or meets the water beyond MAX_DISTANCE) keeps the
    photo; a search must not mistake that for a good match, so it penalises coverage below 1."""
    from .kernel import MAX_DISTANCE

    cam = Camera.from_params(params, images.aspect)
    hgt, wid = images.mask.shape
    x0, y0, x1, y1 = _window(window)
    r0, r1 = int(np.floor(y0 * hgt)), max(int(np.ceil(y1 * hgt)), int(np.floor(y0 * hgt)) + 1)
    c0, c1 = int(np.floor(x0 * wid)), max(int(np.ceil(x1 * wid)), int(np.floor(x0 * wid)) + 1)
    per_row = is_water(images.mask[r0:r1, c0:c1]).sum(axis=1)
    total = per_row.sum()
    if total == 0:
        return 1.0
    v = (np.arange(r0, r1) + 0.5) / hgt
    d = cam.rays(np.full_like(v, 0.5), v)
    seen = (d[:, 1] < -1e-4) & (cam.height / np.maximum(-d[:, 1], 1e-12) <= MAX_DISTANCE)
    return float(per_row[seen].sum() / total)
