"""Synthetic composites and pseudo-labels (training data)."""

from __future__ import annotations

import numpy as np
import pytest

from stillwave_train.segment.data import IGNORE, make_composite, pseudo_label, random_params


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
    from stillwave_train.segment.data import augment_dry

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


def test_mining_keeps_the_hardest_composites_with_a_cap_per_photo(tmp_path):
    import json

    from stillwave_train.segment.train import mine_composites

    # Six 64x64 composites: water fills the lowest `n` rows; the predictor calls the lower
    # half water. Two sky photos, drawn per composite as make_composites draws them.
    files, seed = [], 5
    for i, n in enumerate([32, 8, 60, 30, 4, 40]):
        lab = np.zeros((64, 64), np.uint8)
        lab[64 - n:] = 1
        f = tmp_path / f"{i:05d}.npz"
        np.savez(f, image=np.zeros((64, 64, 3), np.uint8), label=lab)
        files.append(f)
    photos = [tmp_path / "a.jpg", tmp_path / "b.jpg"]

    def lower_half(batch):
        p = np.zeros(batch.shape[:3], np.float32)
        p[:, 256:] = 1.0  # a 64x64 composite is enlarged to the 512 patch (SegmentSettings.upscale_small)
        return p

    kept = mine_composites(tmp_path, [(files, seed)], photos, lower_half, keep=4, per_photo=0.5)
    rec = json.loads((tmp_path / "mined.json").read_text())
    # IoUs 1, 0.25, 0.53, 0.94, 0.125, 0.8; seed 5 draws photo b for all but composite 1, so
    # b may give only 2 of the 4: the hardest two of b (4, 2) and a's one (1); 5 is left out.
    assert kept == [files[4], files[1], files[2]] and rec["candidates"] == 6
    assert [r["iou"] for r in rec["kept"]] == pytest.approx([4 / 32, 8 / 32, 32 / 60], abs=0.02)
    assert rec["per_photo"] == {str(photos[1]): 2, str(photos[0]): 1}
    # Cached: a second call returns the same selection without scoring.
    assert mine_composites(tmp_path, [(files, seed)], photos, None, keep=4, per_photo=0.5) == kept


def test_reeds_and_posts_stand_in_the_water_as_dry_strokes():
    sky = np.random.default_rng(2).integers(0, 255, (200, 260, 3), dtype=np.uint8)
    plain = make_composite(sky, np.random.default_rng(11), 128)
    off = make_composite(sky, np.random.default_rng(11), 128, posts=0.0)
    assert np.array_equal(plain[0], off[0]) and np.array_equal(plain[1], off[1])  # off: the same stream
    n_cut = 0
    for seed in range(11, 17):
        img, lab = make_composite(sky, np.random.default_rng(seed), 128, posts=1.0)
        base = make_composite(sky, np.random.default_rng(seed), 128)[1]
        cut = (base == 1) & (lab == 0)  # water that became dry: the strokes
        assert not ((base == 0) & (lab == 1)).any()  # nothing dry became water
        n_cut += int(cut.sum())
        if cut.any():
            # thin strokes: most columns of the cut hold few of its pixels' width in a row
            assert cut.sum() < 0.3 * (base == 1).sum()
    assert n_cut > 50


def test_dry_foreground_lies_in_front_of_the_water():
    """--foreground: a bank or pier between the camera and the water, labelled dry, always
    leaving some water behind it; foreground=0 is the same random stream as before."""
    sky = np.random.default_rng(3).integers(0, 255, (200, 260, 3), dtype=np.uint8)
    plain = make_composite(sky, np.random.default_rng(5), 128)
    off = make_composite(sky, np.random.default_rng(5), 128, foreground=0.0)
    assert np.array_equal(plain[0], off[0]) and np.array_equal(plain[1], off[1])
    n_front = 0
    for seed in range(5, 13):
        img, lab = make_composite(sky, np.random.default_rng(seed), 128, foreground=1.0)
        base = make_composite(sky, np.random.default_rng(seed), 128)[1]
        assert not ((base == 0) & (lab == 1)).any()  # nothing dry became water
        if ((base == 1) & (lab == 0)).any():
            assert (lab == 1).sum() >= 0.03 * lab.size  # water is left behind the foreground
            # in front: in some column, dry ground lies below water (a second shoreline)
            below = (lab == 0) & (np.cumsum(lab == 1, axis=0) > 0)
            front = below & (base == 1)
            assert front.any()
            n_front += int(front.sum())
            assert not np.array_equal(img, make_composite(sky, np.random.default_rng(seed), 128)[0])
    assert n_front > 0.05 * 128 * 128


def test_calm_water_changes_only_the_waves():
    """--calm: low wind and chop; the label (where the water is) stays the same, the rendered
    water changes; calm=0 is the same random stream as before."""
    sky = np.random.default_rng(4).integers(0, 255, (200, 260, 3), dtype=np.uint8)
    plain = make_composite(sky, np.random.default_rng(8), 96)
    off = make_composite(sky, np.random.default_rng(8), 96, calm=0.0)
    assert np.array_equal(plain[0], off[0]) and np.array_equal(plain[1], off[1])
    calm = make_composite(sky, np.random.default_rng(8), 96, calm=1.0)
    water = plain[1] == 1
    assert water.any() and not np.array_equal(plain[0][water], calm[0][water])
    assert np.array_equal(plain[1], calm[1])  # the same shoreline: only the waves differ


def test_foreground_texture_only_from_what_the_teacher_calls_dry():
    """A texture strip the teacher calls water gives no foreground (a lake pasted as "dry
    ground" would teach the network to call real water in front dry)."""
    sky = np.random.default_rng(3).integers(0, 255, (200, 260, 3), dtype=np.uint8)
    obj = np.random.default_rng(9).integers(0, 255, (180, 240, 3), dtype=np.uint8)
    wet, dry = np.full(obj.shape[:2], 255, np.uint8), np.zeros(obj.shape[:2], np.uint8)
    n_dry = n_fg = 0
    for seed in range(5, 13):
        base = make_composite(sky, np.random.default_rng(seed), 128, objects=obj, foreground=1.0)
        with_dry = make_composite(sky, np.random.default_rng(seed), 128, objects=obj, foreground=1.0, objects_water=dry)
        assert np.array_equal(base[1], with_dry[1]) and np.array_equal(base[0], with_dry[0])
        n_dry += int((with_dry[1] == 0).sum())
        with_wet = make_composite(sky, np.random.default_rng(seed), 128, objects=obj, foreground=1.0, objects_water=wet)
        no_fg = make_composite(sky, np.random.default_rng(seed), 128, objects=obj)
        # no ground in front: the composite without a foreground (nothing draws after it)
        assert np.array_equal(with_wet[0], no_fg[0]) and np.array_equal(with_wet[1], no_fg[1])
        n_fg += int(not np.array_equal(base[1], no_fg[1]))
    assert n_dry > 0 and n_fg >= 4  # most seeds do get a foreground when the strip is dry
