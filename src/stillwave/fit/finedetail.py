"""The detail term at the scale the water is shown: small windows of the water rendered
at the photo's own resolution (and at a 1080-line video's, for bigger photos) with the video's FFT
grid, whose luminance-gradient magnitude is compared with the photo's in the same windows.

Why: the energy's crop is scored at 128-256 px with a 128² FFT grid, which has no waves shorter
than two of its cells (2-16 m at the patch sizes searched). In those frames a storm looks as
finely detailed as a calm lake's ripples, so a search on the crop alone buys ripple detail with
wind and choppiness, and its sets rendered for the video (512² grid, 1080 lines) or judged at the
photo's size come out 1.2-2.3 times rougher than the photo (docs/FIT.md). The windows show
the sea that is shown: the short waves and their scale in pixels are the video's.

The statistic is pooled per resolution level over the windows' water pixels, at box scales 1 and 2
of the window, so it is an image statistic of the photo at that resolution like the coarse detail
term's, not a parameter prior. Windows are chosen once per scene, deterministically: F x F squares
that are (almost) all water, centred at evenly spaced quantiles of the water's rows (the judge
weighs every water pixel alike; the near water has more of them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..masks import is_water
from ..params import Params
from .detail import gradient_means, scaled_water

__all__ = ["FineDetail", "FINE_GRID", "FINE_WINDOW", "FINE_WINDOWS", "FINE_SCALES", "VIDEO_LINES", "pick_windows"]

#: FFT grid of the windows: the video's (RenderSettings().grid).
FINE_GRID = 512
#: Side of a window in pixels of its level.
FINE_WINDOW = 64
#: Windows per level.
FINE_WINDOWS = 3
#: Box-downsampling factors within a window.
FINE_SCALES = (1, 2)
#: Lines of the video level (a 1080p video), used when the photo has more than 1.5 times as many.
VIDEO_LINES = 1080
#: Share of a window that must be water (lowered to FALLBACK_WATER when no window is that wet).
MIN_WATER = 0.9
FALLBACK_WATER = 0.6


def pick_windows(mask: np.ndarray, size: int = FINE_WINDOW, count: int = FINE_WINDOWS) -> list[tuple[int, int]]:
    """Top-left corners (x, y) of up to ``count`` size x size windows of ``mask`` that are mostly
    water, at evenly spaced quantiles of the candidate centres' rows (empty when none fits)."""
    import cv2

    h, w = mask.shape
    if h < size or w < size:
        return []
    water = is_water(mask).astype(np.float32)
    frac = cv2.boxFilter(water, -1, (size, size), normalize=True, borderType=cv2.BORDER_CONSTANT)
    half = size // 2
    # a centre (r, c) covers rows r - half .. r - half + size - 1; keep those fully inside
    valid = np.zeros_like(frac, dtype=bool)
    valid[half : h - size + half + 1, half : w - size + half + 1] = True
    for need in (MIN_WATER, FALLBACK_WATER):
        ys, xs = np.nonzero(valid & (frac >= need))
        if len(ys):
            break
    else:
        return []
    order = np.lexsort((xs, ys))
    ys, xs = ys[order], xs[order]
    out: list[tuple[int, int]] = []
    for k in range(count):
        q = (k + 0.5) / count
        i = min(int(q * len(ys)), len(ys) - 1)
        row = ys[i]
        # the row's candidates: the one at the same quantile across the row (spread left to right)
        lo, hi = np.searchsorted(ys, row, "left"), np.searchsorted(ys, row, "right")
        j = lo + min(int(((k * 0.618034) % 1.0) * (hi - lo)), hi - lo - 1)
        out.append((int(xs[j]) - half, int(row) - half))
    return list(dict.fromkeys(out))


@dataclass
class _Level:
    images: object  #: SceneImages at this level's resolution
    windows: list  #: normalised (x0, y0, x1, y1)
    water: list  #: per window (F, F) bool
    weights: np.ndarray  #: (n_windows, len(FINE_SCALES)) water cells per window and scale (pooling weights)
    target: np.ndarray  #: (len(FINE_SCALES),) the photo's pooled gradient means


class FineDetail:
    """Gradient statistics of the water at the shown scale, for the photo and for candidates."""

    def __init__(self, images, *, seed: int, time: float, march_steps: int = 32, grid: int = FINE_GRID,
                 size: int = FINE_WINDOW, count: int = FINE_WINDOWS):
        from ..render import RenderSettings

        self.settings = RenderSettings(grid=grid, seed=seed, march_steps=march_steps)
        self.time = float(time)
        self.size = int(size)
        w, h = images.size
        scales = [1.0]
        if h > 1.5 * VIDEO_LINES:
            scales.append(VIDEO_LINES / h)
        self.levels: list[_Level] = []
        for s in scales:
            im = images if s == 1.0 else images.resized(max(16, int(round(w * s))), max(16, int(round(h * s))))
            iw, ih = im.size
            corners = pick_windows(im.mask, self.size, count)
            if not corners:
                continue
            wins = [(x / iw, y / ih, (x + self.size) / iw, (y + self.size) / ih) for x, y in corners]
            water = [is_water(im.mask[y : y + self.size, x : x + self.size]) for x, y in corners]
            crops = np.stack([im.photo[y : y + self.size, x : x + self.size] for x, y in corners])
            weights = np.array([[float(scaled_water(m, f).sum()) for f in FINE_SCALES] for m in water])
            target = self._pool(crops[:, None], water, weights)[0]
            self.levels.append(_Level(im, wins, water, weights, target))
        self.target = np.concatenate([lv.target for lv in self.levels]) if self.levels else np.zeros(0)

    @property
    def active(self) -> bool:
        return bool(self.levels)

    @staticmethod
    def _pool(frames: np.ndarray, water: Sequence[np.ndarray], weights: np.ndarray) -> np.ndarray:
        """(B, len(FINE_SCALES)) gradient means pooled over windows, each weighted by its water
        cells at that scale: frames (n_win, B, F, F, 3)."""
        g = np.stack([gradient_means(frames[k], water[k], FINE_SCALES) for k in range(frames.shape[0])])
        return (g * weights[:, None, :]).sum(axis=0) / np.maximum(weights.sum(axis=0), 1.0)[None]

    def grads(self, params: Sequence[Params]) -> np.ndarray:
        """(B, n_levels * len(FINE_SCALES)) the candidates' pooled gradient means (colours as given)."""
        from ..render import render_windows

        params = list(params)
        out = []
        for lv in self.levels:
            frames = render_windows(lv.images, params, self.time, windows=lv.windows, size=(self.size, self.size),
                                    settings=self.settings)
            out.append(self._pool(frames, lv.water, lv.weights))
        return np.concatenate(out, axis=1) if out else np.zeros((len(params), 0))
