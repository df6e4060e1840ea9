"""Water segmentation (paper §2): the progressive patch-based network and the segment stage.

    from stillwave.segment import segment_scene, SegmentSettings
    segment_scene(scene, SegmentSettings(max_edge=1024))        # -> SegmentOutput (mask.png, ...)

Names are imported lazily so that `import stillwave` does not import torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "segment_scene": ".stage",
    "SegmentSettings": ".stage",
    "SegmentOutput": ".stage",
    "contact_sheet": ".stage",
    "segment_water": ".infer",
    "PatchSettings": ".infer",
    "SegmentResult": ".infer",
    "build_water": ".build",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
