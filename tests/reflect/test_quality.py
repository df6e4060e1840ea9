"""The shipped network on calm synthetic scenes rendered by our renderer: the predicted texture
is close to its source.

The renderer multiplies the reflection by the water colour per channel (C = R·(F + (1 − F)·oc)),
so from the water alone the texture's colour is only known up to a per-channel gain, which the
fit stage solves later (the water colour). "Close" is therefore tested up to that gain (each
pair's best per-channel gain, realism_judge's l1_gain) against the baselines (the rendered patch
itself and its blurs), for the plain network also plainly (it undoes the water's colour), and up
to a per-channel affine colour map, where it must match the source's structure.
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
    """The texture through the weights' own formulation (plain sRGB, or colour-normalised and
    multiplied back by the input's water mean), from the 8-bit rendered patches, all water."""
    from stillwave_train.reflect.train import predict_pairs

    return predict_pairs(net, np.rint(x * 255).astype(np.uint8), np.ones(x.shape[:3], np.float32))


COLOUR_WEIGHTS = DEFAULT_WEIGHTS.with_name("reflect_unet_colour.safetensors")
PLAIN_WEIGHTS = DEFAULT_WEIGHTS.with_name("reflect_unet.safetensors")


@pytest.mark.parametrize("weights", [PLAIN_WEIGHTS, COLOUR_WEIGHTS], ids=["plain", "colour"])
def test_calm_water_gives_back_its_source_texture(weights):
    from stillwave.reflect.build import load_net
    from stillwave_train.reflect.train import l1_gain

    if not weights.is_file():
        pytest.skip(f"{weights.name} is not shipped")
    x, y = _calm_pairs()
    net = load_net(weights)
    p = _predict(net, x)
    ones = np.ones(x.shape[:3], np.float32)
    blurs = [np.stack([cv2.GaussianBlur(t, (0, 0), s) for t in x]) for s in (1, 2, 4, 8)]
    if float(net.cfg.norm_ref) == 0.0:
        # The plain sRGB network undoes the water's colour, so it must beat the baselines in
        # plain L1, the best blur x the best global gain included (issue 18).
        pc = np.clip(p, 0, 1)
        l1 = float(np.abs(pc - y).mean())
        ident = float(np.abs(x - y).mean())
        blur = min(float(np.abs(b - y).mean()) for b in blurs)
        assert l1 < 0.8 * min(ident, blur), (l1, ident, blur)
        blur_gain = min(float(np.abs(np.clip(b * g, 0, 1) - y).mean()) for b in [x] + blurs for g in np.arange(1.0, 6.01, 0.25))
        assert l1 < blur_gain, (l1, blur_gain)
    else:
        # The colour-normalised network keeps the photo's colours by design (the fit's water
        # colour absorbs a per-channel gain), so what it promises is the texture up to one gain
        # per channel: realism_judge's l1_gain (each pair's best per-channel gain) must beat
        # the rendered patch itself and each of its blurs. (Measured 2026-12-22: 0.057 against
        # 0.060; the previous colour weights, 0.067, fail it.)
        gain = l1_gain(p, y, ones)
        gain_base = min(l1_gain(b, y, ones) for b in [x] + blurs)
        assert gain < 0.97 * gain_base, (gain, gain_base)
    # up to the colour the water hides, the texture is the source's
    l1_affine = float(np.mean([np.abs(_affine_fit(pi, yi) - yi).mean() for pi, yi in zip(p, y)]))
    assert l1_affine < 0.05, l1_affine
    # and it stays sharp: the horizontal gradient energy is not washed out (for the colour-
    # normalised network relative to the brightness, which it leaves to the fit's water colour;
    # the plain one is held to the absolute figure, as before the colour network existed)
    if float(net.cfg.norm_ref) == 0.0:
        gp, gy = np.abs(np.diff(p, axis=2)).mean(), np.abs(np.diff(y, axis=2)).mean()
    else:
        gp = np.abs(np.diff(p / max(float(p.mean()), 1e-6), axis=2)).mean()
        gy = np.abs(np.diff(y / max(float(y.mean()), 1e-6), axis=2)).mean()
    assert gp > 0.3 * gy, (gp, gy)
