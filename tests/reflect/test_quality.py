"""The shipped network on calm synthetic scenes rendered by our renderer: the predicted texture
is close to its source.

The renderer multiplies the reflection by the water colour per channel (C = R·(F + (1 − F)·oc)),
so from the water alone the texture's colour is only known up to a per-channel gain, which the
fit stage solves later (the water colour). "Close" is therefore tested up to that gain (each
pair's best per-channel gain, realism_judge's l1_gain) against the baselines (the rendered patch
itself and its blurs), and up to a per-channel affine colour map, where it must match the
source's structure.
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


def _predict(net, x: np.ndarray) -> np.ndarray:
    """The texture through the weights' own formulation (colour-normalised and multiplied back
    by the input's water mean), from the 8-bit rendered patches, all water."""
    from stillwave_train.reflect.train import predict_pairs

    return predict_pairs(net, np.rint(x * 255).astype(np.uint8), np.ones(x.shape[:3], np.float32))


COLOUR_WEIGHTS = DEFAULT_WEIGHTS.with_name("reflect_unet_colour.safetensors")


def test_calm_water_gives_back_its_source_texture():
    from stillwave.reflect.build import load_net
    from stillwave_train.reflect.train import l1_gain

    if not COLOUR_WEIGHTS.is_file():
        pytest.skip(f"{COLOUR_WEIGHTS.name} is not shipped")
    x, y = _calm_pairs()
    net = load_net(COLOUR_WEIGHTS)
    assert float(net.cfg.norm_ref) > 0, "reflect_unet_colour is the colour-normalised network"
    p = _predict(net, x)
    ones = np.ones(x.shape[:3], np.float32)
    blurs = [np.stack([cv2.GaussianBlur(t, (0, 0), s) for t in x]) for s in (1, 2, 4, 8)]
    # The colour-normalised network keeps the photo's colours by design (the fit's water colour
    # absorbs a per-channel gain), so what it promises is the texture up to one gain per
    # channel: realism_judge's l1_gain (each pair's best per-channel gain) must beat the
    # rendered patch itself and each of its blurs.
    gain = l1_gain(p, y, ones)
    gain_base = min(l1_gain(b, y, ones) for b in [x] + blurs)
    assert gain < 0.97 * gain_base, (gain, gain_base)
    # up to the colour the water hides, the texture is the source's
    l1_affine = float(np.mean([np.abs(_affine_fit(pi, yi) - yi).mean() for pi, yi in zip(p, y)]))
    assert l1_affine < 0.05, l1_affine
    # and it stays sharp: the horizontal gradient energy, relative to the brightness (which the
    # network leaves to the fit's water colour), is not washed out
    gp = np.abs(np.diff(p / max(float(p.mean()), 1e-6), axis=2)).mean()
    gy = np.abs(np.diff(y / max(float(y.mean()), 1e-6), axis=2)).mean()
    assert gp > 0.3 * gy, (gp, gy)
