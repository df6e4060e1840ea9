"""The time-lapse video's frame loop: the cross-fade's blend and the looks' images at the output size."""

from __future__ import annotations

import numpy as np
import pytest

from stillwave.timelapse.video import _blend


@pytest.mark.parametrize("shape", [(36, 64, 3), (7, 5, 3), (1, 1, 3), (300, 200, 3)])
def test_blend_is_the_float32_numpy_blend_bit_for_bit(shape):
    """_blend (a parallel numba pass) rounds exactly as the numpy expression it replaced."""
    rng = np.random.default_rng(sum(shape))
    a = rng.integers(0, 256, shape, dtype=np.uint8)
    b = rng.integers(0, 256, shape, dtype=np.uint8)
    a.flat[:4] = (0, 255, 0, 255)
    b.flat[:4] = (255, 0, 0, 255)
    for w in (1e-9, 0.1, 0.25, 0.5, 1 / 3, 0.72, 0.999999):
        ref = np.clip(a.astype(np.float32) * (1.0 - w) + b.astype(np.float32) * w + 0.5, 0, 255).astype(np.uint8)
        assert np.array_equal(_blend(a, b, w), ref), w
    assert _blend(a, b, 0.0) is a and _blend(a, b, 1.0) is b
    with pytest.raises(ValueError):
        _blend(a, b[..., :2], 0.5)
