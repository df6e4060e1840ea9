"""Reflection texture generation (paper §3): a residual UNet trained on pairs rendered by our
own renderer, Gaussian-weighted patch stitching and Telea inpainting.

    from stillwave.reflect import load_net, predict_reflection
    tex = predict_reflection(photo, mask, load_net())   # (H, W, 3) uint8

Names are imported lazily so that the CLI can list this stage without importing torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "load_net": ".build",
    "predict_reflection": ".infer",
    "InferSettings": ".infer",
    "NetConfig": ".net",
    "ReflectionUNet": ".net",
    "masked_l1": ".net",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
