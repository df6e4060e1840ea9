"""The reflect stage as a Python call: a scene's reflection texture (paper §3) -> reflection.png.

    from stillwave.reflect import reflect_scene, ReflectSettings
    out = reflect_scene("lake/", ReflectSettings(work_size=512))
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..scene import REFLECTION_FILE, Scene, as_scene
from .settings import InferSettings

__all__ = ["ReflectSettings", "ReflectOutput", "reflect_scene"]


@dataclass(frozen=True)
class ReflectSettings:
    """How the texture is predicted (the defaults are `stillwave reflect`'s)."""

    work_size: int = InferSettings.work_size
    """longest side in pixels at which patches are predicted (0 = full resolution, much slower)"""
    weights: str | Path | None = None
    """other network weights (safetensors with a JSON beside it) instead of the shipped ones"""
    check_sha256: bool = True
    """refuse weights without a JSON whose sha256 matches"""
    threads: int = 0
    """torch threads (0 = torch's default)"""
    balance: float = InferSettings.balance
    """plain weights only: show the network its water at this grey mean colour and give the
    photo's colours back (0 = off; InferSettings.balance)"""
    photo_share: float = InferSettings.photo_share
    """share of the texture taken from the photo itself, de-rippled and brought to the network's
    mean colour (0 = the network alone; InferSettings.photo_share)"""
    photo_blur: float = InferSettings.photo_blur
    """the de-rippling blur of that share, pixels per 1024 of the height"""
    dim_channel: float = InferSettings.dim_channel
    """a channel darker than this fraction of the brightest (mean over the water) takes its
    structure partly from the luminance (0 = off; InferSettings.dim_channel)"""

    def infer_settings(self) -> InferSettings:
        return InferSettings(work_size=self.work_size, balance=self.balance, photo_share=self.photo_share,
                             photo_blur=self.photo_blur, dim_channel=self.dim_channel)

    def validate(self) -> None:
        if self.work_size < 0 or (0 < self.work_size < 224):
            raise InputError(f"--work-size must be 0 or at least 224, got {self.work_size}")
        if not 0.0 <= self.balance <= 1.0:
            raise InputError(f"--balance must be in [0, 1], got {self.balance}")
        if not 0.0 <= self.photo_share <= 1.0:
            raise InputError(f"--photo-share must be in [0, 1], got {self.photo_share}")
        if not 0.0 <= self.photo_blur <= 64.0:
            raise InputError(f"--photo-blur must be in [0, 64] pixels per 1024 of the height, got {self.photo_blur}")
        if not 0.0 <= self.dim_channel < 1.0:
            raise InputError(f"--dim-channel must be in [0, 1), got {self.dim_channel}")
        if self.threads < 0:
            raise InputError(f"--threads must be 0 or positive, got {self.threads}")


@dataclass(frozen=True)
class ReflectOutput:
    """What reflect_scene wrote."""

    reflection: Path
    size: tuple[int, int]
    """(width, height)"""
    seconds: float


def reflect_scene(scene: Scene | str | Path, settings: ReflectSettings = ReflectSettings()) -> ReflectOutput:
    """Predict the scene's reflection texture from its photo and water mask and write it."""
    settings.validate()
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
    tex = predict_reflection(photo, mask, net, settings.infer_settings())
    dt = time.perf_counter() - t0
    scene.set_reflection(tex, source="network")
    scene.record("reflection", source="network", weights=str(settings.weights or "bundled"),
                 work_size=settings.work_size, balance=settings.balance, photo_share=settings.photo_share,
                 photo_blur=settings.photo_blur, dim_channel=settings.dim_channel, seconds=round(dt, 2))
    scene.save()
    h, w = tex.shape[:2]
    return ReflectOutput(scene.file(REFLECTION_FILE), (w, h), dt)
