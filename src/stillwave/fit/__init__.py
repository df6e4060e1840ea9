"""Estimating the render parameters from the photo (paper §4): energy, searches, colour solve.

    from stillwave.fit import fit_scene, FitSettings
    fit_scene(scene, FitSettings(budget_seconds=30, seed=1))      # -> FitOutput

Names are imported lazily so that `import stillwave` does not import torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "fit_scene": ".stage",
    "FitSettings": ".stage",
    "FitOutput": ".stage",
    "FitInterrupted": ".stage",
    "estimate_params": ".search",
    "FitConfig": ".search",
    "FitResult": ".search",
    "Energy": ".energy",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
