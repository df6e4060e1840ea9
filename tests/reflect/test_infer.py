"""Stitching (Gaussian weights, 80% overlap) and Telea inpainting of the whole-photo texture."""

from __future__ import annotations

import numpy as np
import pytest

from stillwave.errors import NoWaterError
from stillwave.reflect.infer import (
    PATCH,
    ReflectSettings,
    gaussian_window,
    inpaint_non_water,
    patch_origins,
    predict_reflection,
    stitch_patches,
)


@pytest.mark.parametrize("length", [1, 100, 224, 225, 500, 1024, 4032])
def test_patch_origins_cover_with_80_percent_overlap(length):
    o = patch_origins(length)
    assert o[0] == 0
    covered = np.zeros(max(length, PATCH), bool)
    for x in o:
        covered[x : x + PATCH] = True
    assert covered[:length].all()
    if length > PATCH:
        assert o[-1] == length - PATCH
        steps = np.diff(o)
        assert steps.max() <= round(PATCH * 0.2) and steps.min() >= 1


def test_gaussian_window():
    w = gaussian_window()
    assert w.shape == (PATCH, PATCH) and w.dtype == np.float32
    assert w.max() == pytest.approx(1.0, abs=1e-3) and w.min() > 0
    np.testing.assert_allclose(w, w.T)
    np.testing.assert_allclose(w, w[::-1, ::-1])


def test_stitching_a_constant_prediction_gives_a_constant_seamless_texture():
    rng = np.random.default_rng(0)
    h, w = 401, 613
    img = rng.random((h, w, 3), dtype=np.float32)
    water = np.ones((h, w), bool)
    colour = np.array([0.2, 0.5, 0.7], np.float32)
    calls = []

    def predict(tiles):
        calls.append(len(tiles))
        return np.broadcast_to(colour, tiles.shape).copy()

    tex, wsum = stitch_patches(img, water, predict, batch=5)
    assert tex.shape == (h, w, 3) and (wsum > 0).all()
    np.testing.assert_allclose(tex, np.broadcast_to(colour, tex.shape), atol=1e-6)
    # seamless: no step anywhere (the gradient of a constant is zero)
    assert np.abs(np.diff(tex, axis=0)).max() < 1e-6 and np.abs(np.diff(tex, axis=1)).max() < 1e-6
    assert max(calls) <= 5
    assert sum(calls) == len(patch_origins(h)) * len(patch_origins(w))


def test_stitching_an_identity_prediction_returns_the_image():
    rng = np.random.default_rng(1)
    img = rng.random((300, 260, 3), dtype=np.float32)
    tex, _ = stitch_patches(img, np.ones((300, 260), bool), lambda t: t)
    np.testing.assert_allclose(tex, img, atol=1e-5)


def test_stitching_blends_smoothly_between_different_patches():
    # Each patch predicts a constant that depends on its position: the blend must vary
    # gradually (Gaussian weights), with no jump larger than a fraction of the range.
    img = np.zeros((224, 1000, 3), np.float32)
    xs = iter(patch_origins(1000))

    def predict(tiles):
        out = []
        for _ in tiles:
            out.append(np.full((PATCH, PATCH, 3), next(xs) / 1000.0, np.float32))
        return np.stack(out)

    tex, _ = stitch_patches(img, np.ones((224, 1000), bool), predict, batch=1)
    row = tex[112, :, 0]
    assert np.all(np.diff(row) >= -1e-6)  # monotone, as the patch constants are
    assert np.abs(np.diff(row)).max() < 0.02


def test_patches_without_water_are_skipped_and_small_images_are_padded():
    img = np.zeros((100, 150, 3), np.float32)
    water = np.zeros((100, 150), bool)
    water[60:, :] = True
    tex, wsum = stitch_patches(img, water, lambda t: np.full_like(t, 0.5))
    assert tex.shape == (100, 150, 3) and (wsum > 0).all()
    n = []
    tex, wsum = stitch_patches(np.zeros((224, 2000, 3), np.float32), np.pad(np.ones((224, 10), bool), ((0, 0), (0, 1990))), lambda t: n.append(len(t)) or t)
    assert sum(n) < len(patch_origins(2000)) and (wsum[:, 1500:] == 0).all()


def test_inpainting_leaves_no_unfilled_pixel():
    rng = np.random.default_rng(2)
    h, w = 300, 400
    tex = np.zeros((h, w, 3), np.uint8)
    tex[150:] = rng.integers(60, 200, (150, w, 3), dtype=np.uint8)  # known (water) part
    fill = np.zeros((h, w), bool)
    fill[:150] = True
    fill[200:220, 100:180] = True  # a hole inside the water (a boat)
    out = inpaint_non_water(tex, fill, radius=5, coarse_size=128)  # exercises the coarse-then-fine path
    assert out.shape == tex.shape and out.dtype == np.uint8
    filled = out[fill]
    assert filled.min() >= 40 and filled.max() <= 220  # every pixel took a colour from the water, none left black
    np.testing.assert_array_equal(out[~fill], tex[~fill])
    out2 = inpaint_non_water(tex, fill, radius=5, coarse_size=4096)  # single full-resolution pass
    assert out2[fill].min() >= 40
    with pytest.raises(NoWaterError):
        inpaint_non_water(tex, np.ones((h, w), bool))
    with pytest.raises(ValueError):
        inpaint_non_water(tex.astype(np.float32), fill)


def test_predict_reflection_end_to_end_with_a_stand_in_network():
    rng = np.random.default_rng(3)
    h, w = 700, 1100
    photo = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
    mask = np.zeros((h, w), np.uint8)
    mask[400:] = 255
    mask[500:560, 300:420] = 0  # a boat
    colour = np.array([0.25, 0.5, 0.75], np.float32)
    # the network alone (photo_share 0): the stitching and inpainting are what is tested here
    tex = predict_reflection(photo, mask, lambda t: np.broadcast_to(colour, t.shape).copy(),
                             ReflectSettings(work_size=512, photo_share=0.0))
    assert tex.shape == (h, w, 3) and tex.dtype == np.uint8
    # a constant prediction stays constant everywhere, inpainted sky and boat included
    assert np.abs(tex.astype(int) - np.round(colour * 255).astype(int)).max() <= 1


def test_predict_reflection_with_the_network_and_bad_input():
    import torch

    from stillwave.reflect.net import NetConfig, ReflectionUNet

    net = ReflectionUNet(NetConfig(8, 8, 8, 8)).eval()
    photo = np.full((240, 300, 3), 100, np.uint8)
    mask = np.zeros((240, 300), np.uint8)
    mask[120:] = 255
    with torch.no_grad():
        tex = predict_reflection(photo, mask, net)
    assert tex.shape == (240, 300, 3)
    with pytest.raises(NoWaterError):
        predict_reflection(photo, np.zeros((240, 300), np.uint8), net)
    with pytest.raises(ValueError):
        predict_reflection(photo, mask[:100], net)
    with pytest.raises(ValueError):
        predict_reflection(photo.astype(np.float32), mask, net)
