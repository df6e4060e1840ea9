"""The reflect stage as a Python call: a scene's reflection texture (paper §3) -> reflection.png.

    from stillwave.reflect import reflect_scene, ReflectSettings
    out = reflect_scene("lake/", ReflectSettings(work_size=512))
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..io import newer
from ..scene import MASK_FILE, REFLECTION_FILE, Scene, as_scene
from .settings import ReflectSettings

__all__ = ["ReflectSettings", "ReflectOutput", "reflect_scene", "reflection_is_current"]


@dataclass(frozen=True)
class ReflectOutput:
    """What reflect_scene wrote."""

    reflection: Path
    size: tuple[int, int]
    """(width, height)"""
    seconds: float


def reflection_is_current(scene: Scene) -> bool:
    """Whether the scene's reflection texture exists and is newer than its mask."""
    return scene.has("reflection") and newer(scene.file(REFLECTION_FILE), scene.file(MASK_FILE))


def reflect_scene(scene: Scene | str | Path, settings: ReflectSettings = ReflectSettings()) -> ReflectOutput:
    """Predict the scene's reflection texture from its photo and water mask and write it."""
    import torch

    from .build import load_net
    from .infer import predict_reflection

    if settings.threads:
        torch.set_num_threads(settings.threads)
    scene = as_scene(scene)
    photo = scene.photo()
    mask = scene.mask()
    net = load_net(settings.weights, check_sha256=settings.check_sha256)
    t0 = time.perf_counter()
    tex = predict_reflection(photo, mask, net, settings)
    dt = time.perf_counter() - t0
    scene.set_reflection(tex, source="network")
    scene.record("reflection", source="network", weights=str(settings.weights or "bundled"),
                 work_size=settings.work_size, photo_share=settings.photo_share,
                 photo_blur=settings.photo_blur, dim_channel=settings.dim_channel, seconds=round(dt, 2))
    scene.save()
    h, w = tex.shape[:2]
    return ReflectOutput(scene.file(REFLECTION_FILE), (w, h), dt)
