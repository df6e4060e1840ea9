"""stillwave: realistic, endlessly looping water animation from a single still photograph.

An implementation of Sugimoto, He, Liao and Sander, "Water Simulation and Rendering from a
Still Photograph", SIGGRAPH Asia 2022.

    import stillwave
    stillwave.animate("lake.jpg", "lake/")          # every stage; docs/API.md shows them one by one

A lazy façade: names are imported on first use, so `import stillwave` imports neither torch nor
numba.
"""

from __future__ import annotations

__version__ = "0.1.0"

from ._lazy import lazy_exports  # noqa: E402 (after __version__: the modules read it)

_EXPORTS = {
    "animate": ".animation",
    "AnimateSettings": ".animation",
    "AnimateOutput": ".animation",
    "example_photo": ".animation",
    "Scene": ".scene",
    "create_scene": ".scene",
    "StillwaveError": ".errors",
    "InputError": ".errors",
    "NoWaterError": ".errors",
    "Interrupted": ".errors",
    "Params": ".params",
    "SegmentSettings": ".segment",
    "ReflectSettings": ".reflect",
    "FitSettings": ".fit",
    "VideoSettings": ".render",
    "StillSettings": ".render",
    "ViewerSettings": ".viewer",
    "TimelapseSettings": ".timelapse.looks",  # the call: stillwave.timelapse.timelapse (a subpackage)
    "batch": ".batch",  # a callable subpackage: stillwave.batch(...) and stillwave.batch.BatchSettings
    "BatchSettings": ".batch",
}
__all__ = list(_EXPORTS)

__getattr__, _dir = lazy_exports(__name__, _EXPORTS)


def __dir__() -> list[str]:
    return _dir() + ["__version__"]
