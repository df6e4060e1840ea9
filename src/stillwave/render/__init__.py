"""The offline water renderer (paper §5): spectrum -> surface (FFT) -> camera rays -> reflection
march -> shading -> composite. Conventions and API: docs/RENDERER.md.

    images = SceneImages.from_arrays(photo, mask, reflection)
    frame = render_frame(images, params, t, size=(w, h))
    frames = render_batch(images, [p1, p2, ...], t, size=(256, 256), window=crop)

A lazy façade: names are imported on first use, so `import stillwave.render` costs nothing until
something renders (numba compiles on first use).
"""

from __future__ import annotations

from .._lazy import lazy_exports

_EXPORTS = {
    "render_video": ".output",
    "render_still": ".output",
    "VideoSettings": ".output",
    "StillSettings": ".output",
    "RenderOutput": ".output",
    "video_is_current": ".output",
    "SceneImages": ".frames",
    "RenderSettings": ".frames",
    "Components": ".frames",
    "render_components_batch": ".frames",
    "components_array": ".frames",
    "shade_batch": ".frames",
    "render_frame": ".frames",
    "render_batch": ".frames",
    "render_windows": ".frames",
    "render_components": ".frames",
    "water_coverage": ".frames",
    "scratch": ".frames",
    "FULL_WINDOW": ".frames",
    "Camera": ".camera",
    "Ball": ".balls",
    "parse_ball": ".balls",
    "horizon_v": ".camera",
    "SurfacePyramid": ".ocean",
    "gaussian_noise": ".ocean",
    "mirror_texture": ".textures",
    # the data layouts and the constants the viewer's GLSL shares with the kernel
    "N_COMPONENTS": ".layout",
    "SH_C0": ".shading",
    "SH_C1": ".shading",
    "WATER_IOR": ".shading",
    "SCHLICK_F0": ".shading",
    "REFLECT_TEXTURE_WEIGHT": ".shading",
    "REFLECT_SH_WEIGHT": ".shading",
    "MAX_DISTANCE": ".kernel",
    "MIN_REFLECT_FRACTION": ".kernel",
    "HORIZON_FADE": ".kernel",
    "FAR_WALL": ".kernel",
    "INTERSECT_STEPS": ".kernel",
    "MAX_SLOPE": ".ocean",
    "MIN_NORMAL_Y": ".ocean",
}
__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
