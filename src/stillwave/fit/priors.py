"""What a photo says about its camera beyond the energy: search boxes and the horizon.

``SEARCH_RANGES``: named boxes for the search's camera numbers, inside the Params ranges (which
stay valid for `--set` edits and the viewer). ``authors``: the span of the authors' 26 published
parameter sets (11 scenes of their demo: height 17.9-74.7 m, angle 68-105 deg, fov 45.1-69.6
deg), a little widened. Not the default: a user's camera 2 m above a lake is real (bench/fit.py's
synthetic scenes have heights of 2-8 m and a fov of 80 deg), and the box comes from the same
demo the realism bench judges with.

``open_water_top(mask)``: the row of the water's top edge when the water looks like open water
(it reaches both sides of the frame with a straight, level top edge), else None; the horizon
prior pulls the camera's horizon (render.horizon_v) to just above it. Not the default either:
the mask alone cannot tell a sea horizon from a lake's straight far shore, above which the
horizon lies hidden (bench/fit.py's synthetic scenes are such lakes).

``CameraPrior``: a soft prior on the camera (opt-in, ``--camera-prior 0.05``; off by default: on the
authors' scenes it moved the fov into the lens band but met no more targets, and it costs the
synthetic suite, docs/FIT.md), added to
the energy like the coverage penalty: nothing inside a band, quadratic outside it.
* the vertical field of view: the lenses photos are taken with. A phone's main camera (26 mm
  equivalent, 4:3) has 53 deg vertically in landscape and 67 deg in portrait; a 24-50 mm lens on a
  3:2 frame 27-53 deg in landscape. So the band is [40, 60] deg for a landscape photo and [40, 70]
  for a portrait one, penalised per 10 deg beyond (the renderer's own range starts at 45). When the
  photo's EXIF gives FocalLengthIn35mmFilm (``exif_vfov``), the band is that lens's vertical field of
  view +- 5 deg instead, clipped into the renderer's [45, 90].
* height and pitch: the span of the paper's 26 published sets (height 17.9-74.7 in the demo's units,
  angle 68-105 deg), as [15, 75] and [65, 105], penalised per octave of height below / above and per
  10 deg of pitch beyond. This part is empirical (the paper's fits, not physics): the renderer's
  lengths are the demo's units (its heights of 50 "m" look at rocks a few metres away), and what a
  low camera gives away is its near water, large faceted plates close to the lens.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..masks import is_water
from ..params import Params

__all__ = ["CameraPrior", "CAMERA_PRIOR_WEIGHT", "exif_vfov", "vfov_from_35mm", "SEARCH_RANGES", "clip_to_ranges", "open_water_top", "horizon_penalty", "HORIZON_WEIGHT",
           "HORIZON_TOLERANCE", "HORIZON_OFFSET"]

SEARCH_RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "full": {},
    "authors": {"height": (15.0, 75.0), "angle": (65.0, 105.0), "fov": (45.0, 70.0)},
}

#: Energy per unit (fraction of the image height) that the horizon lies outside the tolerance.
HORIZON_WEIGHT = 5.0
#: No penalty within this distance (fraction of the height) of the expected horizon row.
HORIZON_TOLERANCE = 0.01
#: The expected horizon lies this far (fraction of the height) above the water's top edge (the
#: 5th percentile of the columns' top rows): a mask stops a little short of the horizon.
HORIZON_OFFSET = 0.01
#: Open water: water in at least this share of the columns, the outermost 1 % of columns included ...
_MIN_COLUMNS = 0.98
#: ... and the top edge level (|slope| in heights per width) and straight (95th percentile of the
#: residuals of a line fit, in heights).
_MAX_SLOPE = 0.06
_MAX_RESIDUAL = 0.02


def clip_to_ranges(p: Params, ranges: dict) -> Params:
    """``p`` with its numbers clipped into the box ``ranges`` ({name: (lo, hi)})."""
    if not ranges:
        return p
    return p.replace(**{k: min(max(getattr(p, k), a), b) for k, (a, b) in ranges.items()})


def open_water_top(mask: np.ndarray) -> float | None:
    """Normalised row (0 top) of the expected horizon when the mask looks like open water, else None."""
    m = is_water(mask)
    h, w = m.shape
    has = m.any(axis=0)
    edge = max(1, w // 100)
    if has.mean() < _MIN_COLUMNS or not (has[:edge].all() and has[-edge:].all()):
        return None
    xs = np.nonzero(has)[0]
    top = np.argmax(m[:, xs], axis=0) / h
    a, b = np.polyfit(xs / w, top, 1)
    resid = np.abs(top - (a * xs / w + b))
    if abs(a) > _MAX_SLOPE or np.percentile(resid, 95) > _MAX_RESIDUAL:
        return None
    return float(np.percentile(top, 5) - HORIZON_OFFSET)


#: The horizon may lie this far (a share of the height) below the water's top edge: the mask's
#: precision (the authors' parameters keep the rule on six scenes, one by 0.5% of the height).
HORIZON_CAP_MARGIN = 0.01


def water_top(mask: np.ndarray) -> float | None:
    """Normalised row (0 top) of the water's top edge: the first row with water in at least
    1/200 of its width (a stray wet pixel does not count); None without water."""
    m = is_water(mask)
    h, w = m.shape
    rows = np.nonzero(m.sum(axis=1) >= max(1, w // 200))[0]
    return float(rows[0] / h) if rows.size else None


def max_pitch(fov_deg: float, cap: float) -> float:
    """The largest camera pitch (deg; 90 = horizontal) whose horizon row, with this vertical fov,
    lies at or above the normalised row ``cap`` (render.camera.horizon_v solved for the angle)."""
    c = (1.0 - 2.0 * cap) * math.tan(math.radians(fov_deg) / 2.0)
    return math.degrees(math.atan2(1.0, c))


def horizon_penalty(params: Params, top: float | None, weight: float = HORIZON_WEIGHT) -> float:
    """weight * max(0, |horizon row - top| - HORIZON_TOLERANCE); 0 when top is None."""
    if top is None or weight <= 0:
        return 0.0
    from ..render import horizon_v

    return float(weight * max(0.0, abs(horizon_v(params) - top) - HORIZON_TOLERANCE))


#: Weight of the camera prior (energy per squared unit of excess: 10 deg of fov or pitch, an
#: octave of height). 0.05: a fov of 70 deg on a landscape photo costs 0.05, 80 deg 0.2, about the
#: energy gap between a good and a poor candidate of the authors' scenes.
CAMERA_PRIOR_WEIGHT = 0.05
#: Vertical fov bands (deg) of ordinary lenses, landscape and portrait photos.
FOV_BAND_LANDSCAPE = (40.0, 60.0)
FOV_BAND_PORTRAIT = (40.0, 70.0)
#: Half-width of the band around the EXIF lens's vertical fov (deg).
EXIF_FOV_TOLERANCE = 5.0
#: The renderer's fov range (Params.fov), which an EXIF fov is clipped into.
_FOV_RANGE = (45.0, 90.0)
#: Height and pitch bands: the paper's 26 published sets, a little widened.
HEIGHT_BAND = (15.0, 75.0)
ANGLE_BAND = (65.0, 105.0)
_DIAG_35MM = math.hypot(36.0, 24.0)


def vfov_from_35mm(f35: float, width: int, height: int) -> float:
    """Vertical field of view (deg) of an image ``width`` x ``height`` (upright) taken with a lens of
    35-mm-equivalent focal length ``f35`` (mm). The equivalent is defined on the diagonal (the 35-mm
    frame's 43.3 mm matched to the image's), so it holds for any aspect and orientation."""
    if not (f35 > 0 and width > 0 and height > 0):
        raise ValueError("focal length and size must be positive")
    d_v = _DIAG_35MM * height / math.hypot(width, height)
    return math.degrees(2.0 * math.atan(d_v / (2.0 * f35)))


def exif_vfov(path, size: tuple[int, int] | None = None) -> float | None:
    """The vertical fov (deg) the photo's EXIF FocalLengthIn35mmFilm gives, or None (no EXIF, no such
    tag, unreadable file). ``size``: the upright (width, height); default: the file's, swapped when
    its EXIF orientation turns it by 90 deg. FocalLength alone is not used: without the sensor size
    it does not give the angle. A digital zoom is trusted as recorded: phones (Apple) include it in
    the 35-mm equivalent of the image they store, which is the zoomed crop."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            ex = im.getexif()
            f35 = ex.get_ifd(0x8769).get(0xA405) if ex else None
            w, h = im.size
            if ex and ex.get(0x0112, 1) in (5, 6, 7, 8):
                w, h = h, w
    except (OSError, ValueError, SyntaxError):
        return None
    try:
        f35 = float(f35)
    except (TypeError, ValueError):
        return None
    if not f35 > 0:
        return None
    if size is not None:
        w, h = size
    return vfov_from_35mm(f35, w, h)


@dataclass(frozen=True)
class CameraPrior:
    """weight * sum of squared excesses beyond the bands (fov and pitch per 10 deg, height per
    octave); 0 inside them."""

    weight: float = CAMERA_PRIOR_WEIGHT
    fov_band: tuple[float, float] = FOV_BAND_LANDSCAPE
    height_band: tuple[float, float] = HEIGHT_BAND
    angle_band: tuple[float, float] = ANGLE_BAND
    source: str = "lenses (landscape)"

    @classmethod
    def for_photo(cls, width: int, height: int, exif_fov: float | None = None,
                  weight: float = CAMERA_PRIOR_WEIGHT) -> "CameraPrior":
        """The prior for a photo of that upright size, centred on its EXIF lens when known."""
        if exif_fov is not None and math.isfinite(exif_fov) and exif_fov > 0:
            c = min(max(exif_fov, _FOV_RANGE[0]), _FOV_RANGE[1])
            lo, hi = max(_FOV_RANGE[0], c - EXIF_FOV_TOLERANCE), min(_FOV_RANGE[1], c + EXIF_FOV_TOLERANCE)
            if hi - lo < 2 * EXIF_FOV_TOLERANCE:  # at the renderer's limit: keep the band's width
                lo, hi = (lo, lo + 2 * EXIF_FOV_TOLERANCE) if lo == _FOV_RANGE[0] else (hi - 2 * EXIF_FOV_TOLERANCE, hi)
            return cls(weight=weight, fov_band=(lo, hi), source=f"EXIF 35-mm equivalent ({exif_fov:.1f} deg)")
        if height > width:
            return cls(weight=weight, fov_band=FOV_BAND_PORTRAIT, source="lenses (portrait)")
        return cls(weight=weight, fov_band=FOV_BAND_LANDSCAPE, source="lenses (landscape)")

    def excess(self, p: Params) -> tuple[float, float, float]:
        """(fov, height, angle) excess beyond the bands, in units of 10 deg, octaves, 10 deg."""
        def out(v, band):
            return max(0.0, band[0] - v, v - band[1])

        f = out(p.fov, self.fov_band) / 10.0
        hlo, hhi = self.height_band
        hgt = max(0.0, math.log2(hlo / p.height), math.log2(p.height / hhi)) if p.height > 0 else math.inf
        a = out(p.angle, self.angle_band) / 10.0
        return f, hgt, a

    def penalty(self, p: Params) -> float:
        if self.weight <= 0:
            return 0.0
        return float(self.weight * sum(e * e for e in self.excess(p)))

    def describe(self) -> dict:
        return {"weight": self.weight, "fov_band": list(self.fov_band), "height_band": list(self.height_band),
                "angle_band": list(self.angle_band), "source": self.source}
