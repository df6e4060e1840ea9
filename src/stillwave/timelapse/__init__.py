"""The reflection-aware colour-transfer time-lapse (paper §6, Fig. 9b; docs/TIMELAPSE.md).

    from stillwave.timelapse import timelapse, TimelapseSettings
    out = timelapse("lake.jpg", "lake_tl/", TimelapseSettings(presets=("dusk", "night")))

A lazy façade: importing it loads neither torch nor numba nor POT.
"""

from __future__ import annotations

from .._lazy import lazy_exports

_EXPORTS = {
    "timelapse": ".looks",
    "TimelapseSettings": ".looks",
    "TimelapseOutput": ".looks",
    "Look": ".looks",
    "MAX_LOOKS": ".looks",
    "GEOMETRY_NAMES": ".looks",
    "median_geometry": ".looks",
    "TEXTURE_MODES": ".looks",
    "PRESETS": ".transfer",
    "Preset": ".transfer",
    "TRANSFER_METHODS": ".transfer",
    "recolor_like": ".transfer",
    "recolor_preset": ".transfer",
    "linear_map": ".transfer",
    "preset_map": ".transfer",
}
__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
