"""The synthetic dataset: sources and their split, random parameters, frames, masks, shards."""

from __future__ import annotations

import numpy as np
import pytest

from stillwave.params import PARAM_SPECS
from stillwave.render.camera import horizon_v
from stillwave_train.reflect import dataset as ds

from .conftest import standin_render


def test_sources_work_without_photos_or_wallpapers(skies_only):
    assert len(skies_only) == 12 and all(s.kind == "sky" for s in skies_only)
    splits = {ds.split_of(s.key) for s in skies_only}
    assert splits <= {"train", "heldout"}
    img = ds.load_source(skies_only[0])
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3


def test_the_split_is_by_source_and_shared_by_variants():
    keys = [f"img{i}" for i in range(400)]
    held = [k for k in keys if ds.split_of(k) == "heldout"]
    assert 0.08 < len(held) / len(keys) < 0.25
    assert ds.split_of("kay") == ds.split_of("kay_dark")
    assert ds.split_of("adwaita-d") == ds.split_of("adwaita-l")
    assert ds._canonical("plasma-summer_1am.jpg") == ds._canonical("summer_1am")


def test_shared_photos_are_found_and_deduplicated(tmp_path):
    (tmp_path / "wp" / "Lake" / "contents" / "images").mkdir(parents=True)
    (tmp_path / "wp" / "Lake" / "contents" / "images" / "1920x1080.jpg").write_bytes(b"x" * 10)
    (tmp_path / "wp" / "Lake" / "contents" / "images" / "5120x2880.jpg").write_bytes(b"x" * 100)
    (tmp_path / "photos").mkdir()
    (tmp_path / "photos" / "plasma-Lake.jpg").write_bytes(b"x" * 50)
    src = ds.collect_sources(shared_photos=tmp_path / "photos", wallpaper_dirs=(tmp_path / "wp",), n_skies=0)
    assert [s.key for s in src] == ["lake"]
    assert src[0].path.endswith("5120x2880.jpg")  # the largest copy wins


def test_random_parameters_are_valid_and_blueish():
    import colorsys

    rng = np.random.default_rng(0)
    for _ in range(50):
        p = ds.sample_params(rng)
        for s in PARAM_SPECS:
            assert s.lo <= getattr(p, s.name) <= s.hi
        h, sat, v = colorsys.rgb_to_hsv(*p.water_color)
        assert 150 / 360 - 1e-6 <= h <= 240 / 360 + 1e-6 and v <= 0.56
    ws = [ds.sample_params(rng).windspeed for _ in range(200)]
    assert min(ws) < 3 and max(ws) > 15


def test_frames_put_the_patch_below_a_straight_boundary_under_the_horizon(skies_only):
    rng = np.random.default_rng(1)
    img = ds.load_source(skies_only[0])
    for _ in range(20):
        f = ds.sample_frame(rng, img)
        x0, y0, x1, y1 = f.window
        fh, fw = f.mask.shape
        assert 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1
        assert y0 >= f.boundary_v >= horizon_v(f.params)
        # square output pixels: the window has the patch's aspect in frame pixels
        assert (x1 - x0) * fw == pytest.approx((y1 - y0) * fh, rel=0.02)
        assert (x1 - x0) * fw >= ds.PATCH - 1  # the texture is not upsampled much
        rows = np.flatnonzero(f.mask[:, 0])
        assert (f.mask[rows[0] :] == 255).all() and (f.mask[: rows[0]] == 0).all()
        np.testing.assert_array_equal(f.texture, f.photo[::-1])  # the image flipped upside down
        gt = ds.texture_patch(f)
        assert gt.shape == (ds.PATCH, ds.PATCH, 3) and gt.dtype == np.uint8


def test_random_masks_are_shapes_and_inverses():
    rng = np.random.default_rng(2)
    ms = [ds.random_mask(rng, 128) for _ in range(200)]
    for m in ms:
        assert m.shape == (128, 128) and m.dtype == np.float32
        assert m.min() >= 0 and m.max() <= 1 and m.max() >= 0.5
    frac = np.array([m.mean() for m in ms])
    assert (frac == 1).mean() > 0.1  # all-water patches
    assert ((frac > 0.05) & (frac < 0.5)).sum() > 10 and ((frac > 0.5) & (frac < 0.95)).sum() > 10


def test_generation_is_seeded_and_resumable(tmp_path, skies_only):
    kw = dict(split="train", n_shards=2, shard_size=3, seed=7, sources=skies_only, renderer=standin_render, log=None)
    a = ds.generate(tmp_path / "a", **kw)
    b = ds.generate(tmp_path / "b", **kw)
    assert len(a) == 2
    for pa, pb in zip(a, b):
        xa, ya, ma = ds.load_shard(pa)
        xb, yb, mb = ds.load_shard(pb)
        np.testing.assert_array_equal(xa, xb)
        np.testing.assert_array_equal(ya, yb)
        assert ma == mb
        assert xa.shape == (3, 224, 224, 3) and ya.dtype == np.uint8
        assert all(ds.split_of(m["source"]) == "train" for m in ma)
    mtime = a[0].stat().st_mtime_ns
    again = ds.generate(tmp_path / "a", **{**kw, "n_shards": 3})
    assert len(again) == 3 and a[0].stat().st_mtime_ns == mtime  # existing shards are kept
    assert ds.list_shards(tmp_path / "a", "train") == again


def test_pairs_rendered_by_the_offline_renderer(skies_only):
    pytest.importorskip("stillwave.render")
    rng = np.random.default_rng(3)
    x, y, frame = ds.render_pair(rng, ds.load_source(skies_only[1]))
    assert x.shape == y.shape == (224, 224, 3) and x.dtype == np.uint8
    assert x.std() > 0  # something was rendered


def test_a_cut_source_cache_file_is_redone(tmp_path):
    """A cache PNG cut short (a kill mid-write, from before the writes were atomic) is read as
    missing and written again, not passed to cv2.cvtColor as None (review R7)."""
    from stillwave.io import save_png

    photo = tmp_path / "lake.png"
    rng = np.random.default_rng(0)
    save_png(photo, rng.integers(0, 255, (40, 60, 3), dtype=np.uint8))
    src = ds.Source("cut-test-lake", path=str(photo))
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / "cut-test-lake.png").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")  # a truncated file
    ds._SOURCE_CACHE.pop(src.key, None)
    img = ds.load_source(src, cache)
    assert img.shape == (40, 60, 3)
    ds._SOURCE_CACHE.pop(src.key, None)
    again = ds.load_source(src, cache)  # now from the rewritten cache file
    assert np.array_equal(again, img)
    assert not list(cache.glob(".*.tmp*"))
