"""Patch grids: where the patches of a tiled network pass start along one axis."""

from __future__ import annotations

__all__ = ["patch_origins"]


def patch_origins(length: int, patch: int, stride: int) -> list[int]:
    """Start offsets along one axis of ``length`` pixels: a regular grid of step ``stride``
    (at least 1), the last patch flush with the end, so every pixel is covered. A length no
    longer than the patch gives one origin, 0 (the caller pads)."""
    if length <= patch:
        return [0]
    xs = list(range(0, length - patch + 1, max(1, stride)))
    if xs[-1] != length - patch:
        xs.append(length - patch)
    return xs
