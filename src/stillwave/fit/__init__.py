"""Estimating the render parameters from the photo (paper §4): energy, searches, colour solve.

    from stillwave.fit import fit_scene, FitSettings
    fit_scene(scene, FitSettings(budget_seconds=30, seed=1))      # -> FitOutput

Names are imported lazily so that `import stillwave` does not import torch.
"""

from __future__ import annotations

from .._lazy import lazy_exports

_EXPORTS = {
    "fit_scene": ".stage",
    "FitSettings": ".settings",
    "FitOutput": ".stage",
    "FitInterrupted": ".stage",
    "estimate_params": ".search",
    "FitResult": ".search",
    "Energy": ".energy",
}
__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
