"""Water segmentation (paper §2): the progressive patch-based network and the segment stage.

    from stillwave.segment import segment_scene, SegmentSettings
    segment_scene(scene, SegmentSettings(max_edge=1024))        # -> SegmentOutput (mask.png, ...)

Names are imported lazily so that `import stillwave` does not import torch.
"""

from __future__ import annotations

from .._lazy import lazy_exports

_EXPORTS = {
    "segment_scene": ".stage",
    "SegmentSettings": ".settings",
    "SegmentOutput": ".stage",
    "contact_sheet": ".stage",
    "segment_water": ".infer",
    "SegmentResult": ".infer",
    "build_water": ".build",
}
__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
