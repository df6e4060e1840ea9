"""What a photo says about its camera beyond the energy (issue 13): search boxes and the horizon.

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
"""

from __future__ import annotations

import numpy as np

from ..masks import WATER_THRESHOLD
from ..params import Params

__all__ = ["SEARCH_RANGES", "clip_to_ranges", "open_water_top", "horizon_penalty", "HORIZON_WEIGHT",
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


def open_water_top(mask: np.ndarray, threshold: int = WATER_THRESHOLD) -> float | None:
    """Normalised row (0 top) of the expected horizon when the mask looks like open water, else None."""
    m = np.asarray(mask) >= threshold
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


def horizon_penalty(params: Params, top: float | None, weight: float = HORIZON_WEIGHT) -> float:
    """weight * max(0, |horizon row - top| - HORIZON_TOLERANCE); 0 when top is None."""
    if top is None or weight <= 0:
        return 0.0
    from ..render import horizon_v

    return float(weight * max(0.0, abs(horizon_v(params) - top) - HORIZON_TOLERANCE))
