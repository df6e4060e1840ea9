"""The real-time viewer: one self-contained WebGL2 page that animates the water over the photo.

Paper §5 (renderer), §6 "Applications" (objects on the water, time-lapse) and the supplemental
"Rendering optimizations" (precomputed wall collisions). The page reproduces the offline
renderer's conventions (docs/RENDERER.md) in GLSL; docs/VIEWER.md describes it.

    from stillwave.viewer import build_viewer, ViewerSettings
    build_viewer(scene, "viewer.html", ViewerSettings(grid=256))

Names are imported lazily (a lazy façade, as stillwave.render).
"""

from __future__ import annotations

from .._lazy import lazy_exports

_EXPORTS = {
    "build_viewer": ".build",
    "ViewerSettings": ".build",
    "build_viewer_html": ".build",
    "build_viewer_from_scene": ".build",
    "param_specs_js": ".build",
}
__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
