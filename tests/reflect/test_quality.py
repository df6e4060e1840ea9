"""The shipped network on calm synthetic scenes rendered by our renderer: the predicted texture
is close to its source.

The renderer multiplies the reflection by the water colour per channel (C = R·(F + (1 − F)·oc)),
so from the water alone the texture's colour is only known up to a per-channel gain, which the
fit stage solves later (the water colour). "Close" is therefore tested twice: plainly, against
the baselines (the rendered patch itself, its best blur, and the best of either times the best
global gain), and up to a per-channel affine
colour map, where it must match the source's structure.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stillwave.reflect.build import DEFAULT_WEIGHTS

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not DEFAULT_WEIGHTS.is_file(), reason="no trained weights shipped yet"),
]


def _calm_pairs(n: int = 8):
    from stillwave_train.reflect import dataset as ds

    pytest.importorskip("stillwave.render")
    sources = ds.collect_sources(n_skies=8)
    held = [s for s in sources if ds.split_of(s.key) == "heldout"]  # sources the network never saw
    rng = np.random.default_rng(5)
    xs, ys = [], []
    for i in range(n):
        img = ds.load_source(held[i % len(held)])
        f = ds.sample_frame(rng, img)
        f = ds.Frame(**{**f.__dict__, "params": f.params.replace(windspeed=1.5, choppiness=0.0)})
        xs.append(ds.render_with_stillwave(f, seed=i))
        ys.append(ds.texture_patch(f))
    return np.stack(xs).astype(np.float32) / 255, np.stack(ys).astype(np.float32) / 255


def _affine_fit(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a mapped onto b by the least-squares gain and offset of each channel."""
    out = np.empty_like(a)
    for c in range(3):
        A = np.stack([a[..., c].ravel(), np.ones(a[..., c].size)], 1)
        k, *_ = np.linalg.lstsq(A, b[..., c].ravel(), rcond=None)
        out[..., c] = (A @ k).reshape(a.shape[:2])
    return out


def test_calm_water_gives_back_its_source_texture():
    import torch

    from stillwave.reflect.build import load_net

    x, y = _calm_pairs()
    net = load_net()
    with torch.inference_mode():
        p = net(torch.from_numpy(x.transpose(0, 3, 1, 2).copy())).clamp(0, 1).permute(0, 2, 3, 1).numpy()
    l1 = float(np.abs(p - y).mean())
    ident = float(np.abs(x - y).mean())
    blur = min(float(np.abs(np.stack([cv2.GaussianBlur(t, (0, 0), s) for t in x]) - y).mean()) for s in (1, 2, 4, 8))
    assert l1 < 0.8 * min(ident, blur), (l1, ident, blur)
    # and beats the best blur x gain (the input, or its best Gaussian blur, times the best global
    # gain, both chosen on these very pairs): "input x a gain" must not pass (issue 18)
    blurred = [x] + [np.stack([cv2.GaussianBlur(t, (0, 0), s) for t in x]) for s in (1, 2, 4, 8)]
    blur_gain = min(float(np.abs(np.clip(b * g, 0, 1) - y).mean()) for b in blurred for g in np.arange(1.0, 6.01, 0.25))
    assert l1 < blur_gain, (l1, blur_gain)
    # up to the colour the water hides, the texture is the source's
    l1_affine = float(np.mean([np.abs(_affine_fit(pi, yi) - yi).mean() for pi, yi in zip(p, y)]))
    assert l1_affine < 0.05, l1_affine
    # and it stays sharp: the horizontal gradient energy is not washed out
    gp = np.abs(np.diff(p, axis=2)).mean()
    gy = np.abs(np.diff(y, axis=2)).mean()
    assert gp > 0.3 * gy, (gp, gy)
