"""The real-time viewer: one self-contained WebGL2 page that animates the water over the photo.

Paper §5 (renderer), §6 "Applications" (objects on the water, time-lapse) and the supplemental
"Rendering optimizations" (precomputed wall collisions). The page reproduces the offline
renderer's conventions (docs/RENDERER.md) in GLSL; docs/VIEWER.md describes it.
"""

from .build import build_viewer_html, build_viewer_from_scene, param_specs_js

__all__ = ["build_viewer_html", "build_viewer_from_scene", "param_specs_js"]
