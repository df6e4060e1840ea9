"""The energy of paper §4.1: E = DISTS(render, photo) + lambda * Hellinger(HSV 24x8x8), lambda = 1,
plus mu * the detail term, mu = :data:`DETAIL_WEIGHT`.

Both images are the crop of the water's bounding box resized to a square (256 x 256 for the
full energy); the candidate is rendered with the full photo's camera restricted to that crop
(the renderer's ``window``) and with a fixed wave seed and time, so a parameter set's energy is
deterministic. The target is the renderer's own resampling of the photo over that window, so
pixels without water are identical in both images.

Variants (:data:`VARIANTS`) trade fidelity for speed; ``full`` is the paper's. The cheap ones
render smaller and give DISTS a smaller input (``tiny`` also marches fewer steps); bench/fit.py
measures how well each ranks candidates like ``full`` (Spearman) and how fast it is.

The detail term (:func:`detail_term`, from detail.py, which finedetail.py shares): the mean over
3 scales (the crop, and box-downsampled by 2 and 4) of |log(mean luminance-gradient magnitude of
the render's water / the photo's)|, inside the water mask. DISTS and the colour histogram hardly
see how much fine ripple a surface has (a smeared, marbled sea and a rippled one score alike:
docs/FIT.md), the image statistic "how much gradient energy does the water carry at each scale"
does; it is a plain image statistic of the photo, like the histogram, not a parameter prior.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import NoWaterError
from ..masks import WATER_THRESHOLD, is_water
from ..params import Params
from .colors import color_stats_batch, solve_colors
from .detail import detail_term, gradient_means
from .variants import DETAIL_WEIGHT, FINE_SHARE, VARIANTS, EnergyVariant, energy_variant
from .dists import DISTS, Backbone, load_backbone
from .histogram import hsv_histograms, hellinger

__all__ = ["EnergyVariant", "VARIANTS", "Energy", "energy_variant", "water_window", "EnergyTerms", "detail_term",
           "DETAIL_WEIGHT", "FINE_SHARE"]

#: lambda of the paper: weight of the colour term.
LAMBDA = 1.0
#: Wave seed and time of every energy evaluation within a fit (fixed: deterministic energies).
SEARCH_SEED = 0
SEARCH_TIME = 0.0
#: Parameter sets per render_components_batch call in Energy.render_solved.
SOLVE_CHUNK = 16
#: Default weight of the colour solve's pull towards the given SH (see colors.solve_colors).
DEFAULT_RIDGE = 0.1




@dataclass(frozen=True)
class EnergyTerms:
    energy: np.ndarray  #: (B,) E_T + lambda E_C + mu E_D
    dists: np.ndarray  #: (B,) E_T
    hist: np.ndarray  #: (B,) E_C
    detail: np.ndarray | None = None  #: (B,) E_D (see detail_term), unweighted


def water_window(mask: np.ndarray) -> tuple[float, float, float, float]:
    """Bounding box (x0, y0, x1, y1) of the water (masks.is_water), normalised image coordinates."""
    if mask.ndim != 2:
        raise ValueError(f"mask must be (H, W), got {mask.shape}")
    ys, xs = np.nonzero(is_water(mask))
    if len(xs) == 0:
        raise NoWaterError(f"the mask has no water (no pixel >= {WATER_THRESHOLD}): nothing to fit")
    h, w = mask.shape
    return (xs.min() / w, ys.min() / h, (xs.max() + 1) / w, (ys.max() + 1) / h)


class Energy:
    """The energy of one scene for one :class:`EnergyVariant`.

    ``images``: :class:`stillwave.render.SceneImages` of the full frame. ``target``: optional
    (h, w, 3) uint8 image to compare with instead of the photo's crop (tests).
    ``solve_colors``: render each candidate's components and replace its 15 colour numbers by
    the least-squares solution before scoring (the search then only explores the geometry).
    """

    def __init__(
        self,
        images,
        variant: str | EnergyVariant = "full",
        *,
        backbone: Backbone | None = None,
        seed: int = SEARCH_SEED,
        time: float = SEARCH_TIME,
        window: Sequence[float] | None = None,
        lam: float = LAMBDA,
        detail: float = DETAIL_WEIGHT,
        fine_share: float = 0.0,
    ):
        from ..render import RenderSettings, render_components

        self.variant = VARIANTS[variant] if isinstance(variant, str) else variant
        v = self.variant
        self.window = tuple(window) if window is not None else water_window(images.mask)
        self.images = _fit_resolution(images, self.window, v.size)
        self.settings = RenderSettings(grid=v.grid, seed=seed, march_steps=v.march_steps)
        self.time = float(time)
        self.lam = lam
        self.detail_weight = float(detail)
        self.backbone = backbone if backbone is not None else load_backbone()
        comp = render_components(self.images, Params(), self.time, size=(v.size, v.size), window=self.window, settings=self.settings)
        self.target = np.clip(np.rint(comp.photo * 255.0), 0, 255).astype(np.uint8)
        self.dists = DISTS(self.target, self.backbone, stages=v.stages, size=v.dists_size, precision=v.precision)
        self._target_hist = hsv_histograms(self.target)[0]
        self.water = _window_mask(self.images.mask, self.window, v.size)
        self._target_grads = gradient_means(self.target[None], self.water)[0]
        # the detail term where the water is shown (finedetail.py), for a share of the term > 0
        self.fine = None
        self.fine_share = float(fine_share)
        if not 0.0 <= self.fine_share <= 1.0:
            raise ValueError(f"fine_share must be in [0, 1], got {fine_share!r}")
        if self.detail_weight > 0 and self.fine_share > 0:
            from .finedetail import FineDetail

            fd = FineDetail(images, seed=seed, time=self.time, march_steps=v.march_steps)
            self.fine = fd if fd.active else None

    @property
    def metric_name(self) -> str:
        return self.dists.name

    # --- rendering -------------------------------------------------------------------------
    def render(self, params: Sequence[Params]) -> np.ndarray:
        """(B, s, s, 3) uint8 frames of the given parameter sets (colours as given)."""
        from ..render import render_batch

        s = self.variant.size
        return render_batch(self.images, list(params), self.time, size=(s, s), window=self.window, settings=self.settings)

    def render_solved(self, params: Sequence[Params], ridges: Sequence[float] | None = None) -> tuple[np.ndarray, list[Params]]:
        """Frames with each set's colours solved by least squares, and the solved sets.

        ``ridges``: per set, the weight pulling the ill-conditioned SH part of the solve towards the
        set's own colours (default :data:`DEFAULT_RIDGE`); the search treats it as one more number.
        """
        from ..render import N_COMPONENTS, components_array, scratch, shade_batch

        s = self.variant.size
        params = list(params)
        frames = np.empty((len(params), s, s, 3), dtype=np.uint8)
        out = []
        target = self.target.astype(np.float32) / 255.0
        ridges = [DEFAULT_RIDGE] * len(params) if ridges is None else list(ridges)
        # a chunk of sets per kernel call: one parallel region and one batched FFT instead of one
        # per set (docs/FIT.md, performance); 3 MB per set
        for c0 in range(0, len(params), SOLVE_CHUNK):
            chunk = params[c0 : c0 + SOLVE_CHUNK]
            # a per-thread buffer kept between calls (render.scratch; the search renders on a
            # worker thread)
            buf = scratch("solve-components", (SOLVE_CHUNK, s, s, N_COMPONENTS), np.float32)
            comps = components_array(self.images, chunk, self.time, size=(s, s), window=self.window,
                                     settings=self.settings, out=buf[: len(chunk)])
            solved = [
                solve_colors(st, p, ridge=float(ridges[c0 + k]))
                for k, (p, st) in enumerate(zip(chunk, color_stats_batch(comps, target)))
            ]
            frames[c0 : c0 + len(chunk)] = shade_batch(comps, solved)
            out.extend(solved)
        return frames, out

    def coverage(self, params: Params) -> float:
        """Share of the crop's water that this candidate's camera shows as water (see render.water_coverage)."""
        from ..render import water_coverage

        return water_coverage(self.images, params, self.window)

    def fine_grads(self, params: Sequence[Params]) -> np.ndarray | None:
        """The fine-detail statistics of these sets (their colours as given) for :meth:`score`;
        None when this energy has no fine-detail term."""
        return None if self.fine is None else self.fine.grads(params)

    # --- scoring ---------------------------------------------------------------------------
    def score(self, frames: np.ndarray, fine: np.ndarray | None = None) -> EnergyTerms:
        """The terms of ``frames``; an energy with a fine-detail term also needs ``fine``, the
        frames' sets' :meth:`fine_grads`: the detail term is then (1 - s) x the crop's + s x the
        windows' (each the mean |log ratio| over its scales), s = ``fine_share``."""
        d = self.dists(frames)
        h = hellinger(hsv_histograms(frames), self._target_hist)
        g = detail_term(gradient_means(frames, self.water), self._target_grads)
        if self.fine is not None:
            if fine is None:
                raise ValueError("this energy has a fine-detail term: score(frames, fine=energy.fine_grads(params))")
            s = self.fine_share
            g = (1.0 - s) * g + s * detail_term(np.asarray(fine), self.fine.target)
        return EnergyTerms(d + self.lam * h + self.detail_weight * g, d, h, g)

    def __call__(self, params: Sequence[Params] | Params, *, solve: bool = False) -> EnergyTerms:
        ps = [params] if isinstance(params, Params) else list(params)
        frames, ps = self.render_solved(ps) if solve else (self.render(ps), ps)
        return self.score(frames, self.fine_grads(ps))


def _window_mask(mask: np.ndarray, window, size: int) -> np.ndarray:
    """(size, size) bool: the water (masks.is_water) of the window, resampled."""
    import cv2

    h, w = mask.shape
    x0, y0, x1, y1 = window
    r0, r1 = int(np.floor(y0 * h)), max(int(np.ceil(y1 * h)), int(np.floor(y0 * h)) + 1)
    c0, c1 = int(np.floor(x0 * w)), max(int(np.ceil(x1 * w)), int(np.floor(x0 * w)) + 1)
    crop = is_water(mask[r0:r1, c0:c1]).astype(np.float32)
    return cv2.resize(crop, (size, size), interpolation=cv2.INTER_AREA) >= 0.5


def _fit_resolution(images, window, size: int):
    """Downscale the full frame so the window covers about 2x the render size (cheaper, no aliasing)."""
    w, h = images.size
    x0, y0, x1, y1 = window
    cw, ch = (x1 - x0) * w, (y1 - y0) * h
    scale = min(1.0, 2.0 * size / max(cw, ch))
    if scale >= 0.999:
        return images
    return images.resized(max(16, int(round(w * scale))), max(16, int(round(h * scale))))
