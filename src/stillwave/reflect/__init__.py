"""Reflection texture generation (paper §3): a residual UNet trained on pairs rendered by our
own renderer, Gaussian-weighted patch stitching and Telea inpainting.

    from stillwave.reflect import load_net, predict_reflection, reflect_scene
    tex = predict_reflection(photo, mask, load_net())   # (H, W, 3) uint8
    reflect_scene(scene)                                # the stage: writes reflection.png

Names are imported lazily so that the CLI can list this stage without importing torch.
"""

from __future__ import annotations

from .._lazy import lazy_exports

_EXPORTS = {
    "reflect_scene": ".stage",
    "ReflectSettings": ".settings",
    "ReflectOutput": ".stage",
    "load_net": ".build",
    "predict_reflection": ".infer",
    "NetConfig": ".net",
    "ReflectionUNet": ".net",
    "masked_l1": ".net",
}
__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
