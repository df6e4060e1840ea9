"""Synthetic composites and pseudo-labels (training data)."""

from __future__ import annotations

import numpy as np

from stillwave.segment.data import IGNORE, make_composite, pseudo_label, random_params


def test_pseudo_label_keeps_only_confident_pixels():
    p = np.array([[0.05, 0.5, 0.95]], np.float32)
    assert pseudo_label(p).tolist() == [[0, IGNORE, 1]]


def test_random_params_are_valid():
    from stillwave.params import PARAM_SPECS

    for s in range(5):
        p = random_params(np.random.default_rng(s))
        for spec in PARAM_SPECS:
            assert spec.lo <= getattr(p, spec.name) <= spec.hi


def test_composite_label_is_water_below_the_shoreline_and_ignores_the_photos_own_water():
    rng = np.random.default_rng(3)
    sky = np.random.default_rng(0).integers(0, 255, (300, 400, 3), dtype=np.uint8)
    own = np.zeros((300, 400), np.uint8)
    own[:, :40] = 255  # the photo's own "water" on its left edge
    img, lab = make_composite(sky, rng, 128, objects=None, sky_water=own)
    assert img.shape == (128, 128, 3) and img.dtype == np.uint8 and lab.shape == (128, 128)
    assert set(np.unique(lab)) <= {0, 1, IGNORE}
    assert (lab == 1).any() and (lab == 0).any()
    # Water is a lower region: in every column, once water starts it continues to the bottom.
    for c in range(0, 128, 16):
        col = lab[:, c] == 1
        if col.any():
            assert col[np.argmax(col):].all()
    # The same draw without the photo's water has no ignored pixels.
    img2, lab2 = make_composite(sky, np.random.default_rng(3), 128, objects=None)
    assert not (lab2 == IGNORE).any() and np.array_equal(img, img2)


def test_dry_land_augmentation():
    from stillwave.segment.data import augment_dry

    sky = np.random.default_rng(1).integers(0, 255, (200, 260, 3), dtype=np.uint8)
    # Off (the default) leaves the random stream alone: the same composite as before the option.
    a = make_composite(sky, np.random.default_rng(7), 96)
    b = make_composite(sky, np.random.default_rng(7), 96, haze=0.0, recolour=0.0)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    # Haze blends towards a bluish grey, strongest at the top.
    frame = np.zeros((100, 50, 3), np.uint8)
    h = augment_dry(frame, np.random.default_rng(0), haze=1.0).astype(int)
    assert h[0].mean() > 4 * h[-1].mean() and (h[0, :, 2] >= h[0, :, 0]).all()
    r = augment_dry(sky, np.random.default_rng(0), recolour=1.0)
    assert r.shape == sky.shape and r.dtype == np.uint8 and not np.array_equal(r, sky)
