"""The texture cannot saturate, and it keeps the photo's colours.

The colour-normalised network (NetConfig.norm_ref > 0) sees the photo divided per channel by
its water's mean colour and gives the texture back in the photo's colours; headroom() stores
any brightness in 8 bits without reaching 254.
"""

from __future__ import annotations

import colorsys

import numpy as np
import pytest
import torch

from stillwave_train.reflect import dataset as ds
from stillwave.reflect.build import DEFAULT_WEIGHTS
from stillwave.reflect.infer import TOP, headroom, predict_reflection
from stillwave.reflect.net import NORM_REF, NetConfig, ReflectionUNet, normalise_pair, water_mean


def _bright_net(level: float, norm_ref: float = NORM_REF) -> ReflectionUNet:
    """A small network whose output is `level` everywhere (far above 1)."""
    net = ReflectionUNet(NetConfig(4, 4, 4, 4, norm_ref=norm_ref)).eval()
    last = net.dec1[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(level)
    return net


def _photo(color, seed=0, size=(300, 400)):
    """(photo uint8, mask uint8): water of one colour with ripples below a textured shore."""
    rng = np.random.default_rng(seed)
    h, w = size
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    ripple = 0.75 + 0.25 * np.sin(x / 7.0 + 3 * np.sin(y / 11.0)) * np.cos(y / 5.0)
    img = np.asarray(color, np.float32)[None, None] * ripple[..., None]
    img = img * (1 + 0.05 * rng.standard_normal((h, w, 1)).astype(np.float32))
    shore = np.asarray([0.35, 0.4, 0.25], np.float32) * (0.7 + 0.3 * rng.random((h, w, 1), dtype=np.float32))
    mask = np.zeros((h, w), np.uint8)
    mask[h // 3 :] = 255
    img = np.where(mask[..., None] > 0, img, shore)
    return np.clip(np.round(img * 255), 0, 255).astype(np.uint8), mask


def _hue_sat(rgb):
    h, s, _ = colorsys.rgb_to_hsv(*np.clip(np.asarray(rgb, float), 1e-6, None) / max(np.max(rgb), 1e-6))
    return h * 360.0, s


def test_headroom_never_reaches_254_and_keeps_each_pixels_colour():
    rng = np.random.default_rng(0)
    tex = rng.uniform(0, 1, (64, 64, 3)).astype(np.float32) * rng.uniform(0.1, 6.0, (64, 64, 1)).astype(np.float32)
    water = np.ones((64, 64), bool)
    out = headroom(tex, water)
    assert out.max() <= TOP and np.round(out * 255).max() < 254
    ratio = out / np.maximum(tex, 1e-9)
    ok = tex.max(-1) > 1e-3
    spread = ratio.max(-1)[ok] / ratio.min(-1)[ok]
    np.testing.assert_allclose(spread, 1.0, rtol=1e-4)  # one factor per pixel: its hue is kept
    # darker pixels stay darker (the compression is monotonic)
    order = np.argsort(tex.max(-1).ravel())
    assert np.all(np.diff(out.max(-1).ravel()[order]) >= -1e-6)
    # a texture already within range is left alone
    dim = tex / tex.max() * 0.5
    np.testing.assert_allclose(headroom(dim, water), dim, atol=1e-7)


@pytest.mark.parametrize("norm_ref", [0.0, NORM_REF])
@pytest.mark.parametrize("level", [1.5, 8.0, 60.0])
def test_the_network_cannot_saturate_the_texture(level, norm_ref):
    photo, mask = _photo((0.7, 0.72, 0.75))
    tex = predict_reflection(photo, mask, _bright_net(level, norm_ref))
    water = mask >= 128
    assert tex[water].max() < 254  # realism_judge's "clipped" is 0
    assert tex[water].max() >= 200  # and the headroom is used, not thrown away


def test_normalised_pairs_keep_the_inputs_colour_and_the_targets_brightness_ratio():
    rng = np.random.default_rng(1)
    y = rng.uniform(0.2, 0.9, (2, 32, 32, 3)).astype(np.float32)
    oc = np.array([0.55, 0.35, 0.15], np.float32)  # brown water
    x = y * oc * 0.8
    m = np.ones((2, 32, 32), np.float32)
    m[1, :10] = 0
    xn, yn, mx = normalise_pair(x, y, m)
    np.testing.assert_allclose(water_mean(xn, m), NORM_REF, rtol=1e-5)
    undone = water_mean(yn, m) * mx / NORM_REF  # what inference gives back
    # the input's colour (brown), at the target's brightness relative to the input
    np.testing.assert_allclose(undone / undone.mean(-1, keepdims=True), mx / mx.mean(-1, keepdims=True), rtol=1e-5)
    np.testing.assert_allclose(undone.mean(-1), water_mean(y, m).mean(-1), rtol=1e-5)


def test_a_target_gain_fixes_the_targets_brightness_and_keeps_its_structure():
    rng = np.random.default_rng(2)
    y = rng.uniform(0.2, 0.9, (2, 32, 32, 3)).astype(np.float32)
    x = y * np.array([0.55, 0.35, 0.15], np.float32) * np.array([0.8, 0.2], np.float32)[:, None, None, None]
    m = np.ones((2, 32, 32), np.float32)
    xn0, _, _ = normalise_pair(x, y, m)
    xn, yn, _ = normalise_pair(x, y, m, NORM_REF, target_gain=1.5)
    np.testing.assert_array_equal(xn, xn0)  # the input is the same
    # both pairs' targets have the same water mean, whatever their darkening (0.8 or 0.2)
    np.testing.assert_allclose(water_mean(yn, m), 1.5 * NORM_REF, rtol=1e-5)
    # and are the target's own pattern per channel
    np.testing.assert_allclose(yn / water_mean(yn, m)[:, None, None, :], y / water_mean(y, m)[:, None, None, :], rtol=1e-5)


def test_water_colours_cover_real_lakes_rivers_and_seas():
    rng = np.random.default_rng(2)
    hsv = np.array([colorsys.rgb_to_hsv(*ds.sample_water_color(rng)) for _ in range(3000)])
    h, s, v = hsv[:, 0] * 360, hsv[:, 1], hsv[:, 2]
    assert ((h > 15) & (h < 50) & (s > 0.25)).mean() > 0.08  # brown
    assert ((h > 60) & (h < 150) & (s > 0.2)).mean() > 0.08  # green
    assert (s < 0.15).mean() > 0.15  # grey
    assert (v > 0.6).mean() > 0.15  # bright overcast
    assert ((h > 150) & (h < 240) & (s > 0.25)).mean() > 0.15  # and blue, the supplemental's
    assert v.max() <= 0.95 and v.min() >= 0.08


def test_components_shaded_again_match_the_renderer():
    pytest.importorskip("stillwave.render")
    srcs = ds.collect_sources(shared_photos=ds.REPO_ROOT / "nonexistent", wallpaper_dirs=(), n_skies=2)
    img = ds.load_source(srcs[0])
    t8, aux, y, fr = ds.render_components_pair(np.random.default_rng(4), img)
    x, y2, fr2 = ds.render_pair(np.random.default_rng(4), img)  # the same draws, a finished image
    np.testing.assert_array_equal(y, y2)
    again = np.rint(ds.shade_components_np(t8, aux, fr.params.water_color, fr.params.sh) * 255)
    assert np.abs(again - x).max() <= 1.0


COLOUR_WEIGHTS = DEFAULT_WEIGHTS.with_name("reflect_unet_colour.safetensors")


@pytest.mark.slow
@pytest.mark.skipif(not COLOUR_WEIGHTS.is_file(), reason="the colour-normalised weights are not shipped")
@pytest.mark.parametrize(
    "name,color",
    [("brown river", (0.45, 0.33, 0.2)), ("green lake", (0.25, 0.4, 0.3)), ("blue sea", (0.15, 0.3, 0.5)), ("sunset", (0.8, 0.45, 0.3))],
)
def test_the_colour_normalised_texture_keeps_the_waters_colour(name, color):
    from stillwave.reflect.build import load_net

    net = load_net(COLOUR_WEIGHTS)
    assert net.cfg.norm_ref > 0, "reflect_unet_colour is the colour-normalised network"
    photo, mask = _photo(color, seed=3)
    tex = predict_reflection(photo, mask, net)
    water = mask >= 128
    pm, tm = photo[water].mean(0), tex[water].astype(np.float64).mean(0)
    ph, ps = _hue_sat(pm)
    th, ts = _hue_sat(tm)
    dh = abs((th - ph + 180) % 360 - 180)
    assert dh < 6 and abs(ts - ps) < 0.08, (name, pm, tm)  # not pushed towards orange or blue
    assert tex[water].max() < 254
    assert tm.mean() >= 0.9 * pm.mean()  # not darker than the photo's water


def test_training_the_normalised_network_on_component_shards(tmp_path):
    """Shards that kept the renderer's components train the colour-normalised network: each
    batch is shaded again with new colours, and the exported weights say they are normalised."""
    from stillwave.reflect.build import load_net
    from stillwave_train.reflect.train import DataPool, build_argparser, train

    rng = np.random.default_rng(5)
    for split in ("train", "heldout"):
        n = 3
        t8 = rng.integers(0, 256, (n, ds.PATCH, ds.PATCH, 3), dtype=np.uint8)
        aux = np.concatenate([rng.uniform(-0.5, 0.5, (n, ds.PATCH, ds.PATCH, 3)), rng.uniform(0.02, 0.3, (n, ds.PATCH, ds.PATCH, 1))], -1).astype(np.float16)
        oc, sh = ds.random_colors(rng)
        x = np.rint(ds.shade_components_np(t8, aux, oc, sh) * 255).astype(np.uint8)
        (tmp_path / "d" / split).mkdir(parents=True)
        ds.write_shard(tmp_path / "d" / split / "shard-00000.npz", x, t8, [{"source": "s"}] * n, tcomp=t8, aux=aux)
    assert ds.load_components(tmp_path / "d" / "train" / "shard-00000.npz")[1].dtype == np.float16
    pool = DataPool(tmp_path / "d", "train")
    assert pool.refresh() == 3
    xa, ya, ma = pool.batch(np.random.default_rng(0), 4, 64, NORM_REF)
    xb, _, _ = pool.batch(np.random.default_rng(1), 4, 64, NORM_REF)
    assert xa.shape == ya.shape == (4, 3, 64, 64) and ma.shape == (4, 1, 64, 64)
    assert float(xa.max()) > 1.0 or float(ya.max()) > 1.0  # normalised: not bounded by 1
    argv = ["--data", str(tmp_path / "d"), "--run", str(tmp_path / "run"), "--steps", "2", "--batch", "2", "--crop", "64",
            "--eval-every", "1", "--eval-pairs", "2", "--min-pairs", "1", "--budget-minutes", "0",
            "--c1", "4", "--c2", "4", "--c3", "4", "--c4", "8", "--norm-ref", str(NORM_REF), "--export", str(tmp_path / "w.safetensors")]
    a = build_argparser().parse_args(argv)
    a.argv = argv
    res = train(a)
    assert res["step"] == 2
    net = load_net(tmp_path / "w.safetensors")
    assert net.cfg.norm_ref == NORM_REF
    import json

    meta = json.loads((tmp_path / "w.json").read_text())
    assert meta["heldout_l1_first_pairs"]["l1_gain"] is not None and meta["config"]["norm_ref"] == NORM_REF


@pytest.mark.skipif(not DEFAULT_WEIGHTS.is_file(), reason="no trained weights shipped")
def test_a_black_and_white_photo_gets_a_grey_texture():
    """A grey photo (R = G = B, water in a band with a pier-like gap, as plasma-ColdRipple) has no
    colour to reflect: the shipped network alone gave its texture green-magenta casts (channel
    spread up to 22 levels, 9.6 on average); the texture must be grey and keep its pattern."""
    import cv2

    from stillwave.reflect.build import load_net
    from stillwave.reflect.infer import is_achromatic

    rng = np.random.default_rng(0)
    h, w = 300, 400
    g = cv2.GaussianBlur(np.clip(rng.normal(128, 40, (h, w)), 0, 255), (0, 0), 3)
    g[150:] = np.clip(g[150:] * 0.6 + 30, 0, 255)
    photo = np.repeat(g[..., None], 3, 2).astype(np.uint8)
    mask = np.zeros((h, w), np.uint8)
    mask[150:] = 255
    mask[200:, 150:250] = 0
    mask[260:, 300:] = 0
    assert is_achromatic(photo)
    tex = predict_reflection(photo, mask, load_net()).astype(np.int16)
    assert (tex.max(-1) - tex.min(-1)).max() == 0
    water = mask >= 128
    assert np.corrcoef(tex[..., 0][water], photo[..., 0][water].astype(float))[0, 1] > 0.3  # still the photo's pattern
    # a colour photo is not greyed: the same photo with a faint blue tint keeps its tint
    tint = photo.copy()
    tint[..., 2] = np.clip(tint[..., 2].astype(np.int16) + 12, 0, 255).astype(np.uint8)
    assert not is_achromatic(tint)
    t2 = predict_reflection(tint, mask, load_net()).astype(np.int16)
    assert (t2[..., 2] - t2[..., 0])[water].mean() > 3
