"""The shipped network on synthetic scenes rendered by our renderer: calm water gives back
(nearly) its source texture, closer than the rendered patch itself or any blur of it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stillwave.reflect.build import DEFAULT_WEIGHTS

pytestmark = pytest.mark.skipif(not DEFAULT_WEIGHTS.is_file(), reason="no trained weights shipped yet")


def _calm_pairs(n: int = 6):
    from stillwave.reflect import dataset as ds

    pytest.importorskip("stillwave.render")
    sources = ds.collect_sources(n_skies=8)
    held = [s for s in sources if ds.split_of(s.key) == "heldout"]
    rng = np.random.default_rng(5)
    xs, ys = [], []
    for i in range(n):
        img = ds.load_source(held[i % len(held)])
        f = ds.sample_frame(rng, img)
        f = ds.Frame(**{**f.__dict__, "params": f.params.replace(windspeed=1.5, choppiness=0.0, angle=min(f.params.angle, 88.0))})
        if f.window[1] < ds.horizon_v(f.params) + 0.02:
            continue
        xs.append(ds.render_with_stillwave(f, seed=i))
        ys.append(ds.texture_patch(f))
    return np.stack(xs), np.stack(ys)


def test_calm_water_gives_back_its_source_texture():
    import torch

    from stillwave.reflect.build import load_net

    x8, y8 = _calm_pairs()
    net = load_net()
    x = x8.astype(np.float32) / 255
    y = y8.astype(np.float32) / 255
    with torch.inference_mode():
        p = net(torch.from_numpy(x.transpose(0, 3, 1, 2).copy())).clamp(0, 1).permute(0, 2, 3, 1).numpy()
    l1 = np.abs(p - y).mean()
    ident = np.abs(x - y).mean()
    blur = min(np.abs(np.stack([cv2.GaussianBlur(t, (0, 0), s) for t in x]) - y).mean() for s in (1, 2, 4, 8))
    assert l1 < 0.1, l1
    assert l1 < 0.8 * min(ident, blur), (l1, ident, blur)
    # sharp: the prediction keeps the texture's edges (gradient energy not washed out)
    gp = np.abs(np.diff(p, axis=2)).mean()
    gy = np.abs(np.diff(y, axis=2)).mean()
    assert gp > 0.4 * gy, (gp, gy)
