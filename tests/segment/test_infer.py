"""Invariants of the progressive patch framework (paper §2) and the guided filter."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from stillwave.segment.settings import SegmentSettings
from stillwave.segment.infer import (guided_upscale, patch_origins, pyramid_sizes, sharpen,
                                     water_probability)


def const(c):
    def predict(batch):
        return np.full(batch.shape[:3], c, np.float32)
    return predict


def test_pyramid_levels():
    s = pyramid_sizes(4032, 3024)
    assert s[0] == (504, 378) and s[-1] == (4032, 3024) and len(s) == 4
    s = pyramid_sizes(16000, 9000)
    assert max(s[0]) <= 512 and max(s[-1]) <= 4096 and s[-1] == (4000, 2250)
    assert pyramid_sizes(300, 200) == [(300, 200)]
    for a, b in zip(s, s[1:]):  # each level twice the previous one
        assert abs(b[0] - 2 * a[0]) <= 1 and abs(b[1] - 2 * a[1]) <= 1


def test_a_photo_smaller_than_a_patch_is_enlarged_not_mirrored():
    """A 320x200 photo is shown to the network as 512x320 (no reflect-padding of its content into
    the patch), and the mask comes back at the photo's size; upscale_small=False keeps the old path."""
    seen = []

    def predict(batch):
        seen.append(batch.copy())
        return np.full(batch.shape[:3], 0.9, np.float32)

    rng = np.random.default_rng(0)
    photo = rng.integers(0, 255, (200, 320, 3), dtype=np.uint8)
    r = water_probability(photo, predict)
    assert r.levels == [(512, 320)] and r.mask.shape == (200, 320)
    # the patch holds the enlarged photo in its top 320 rows and a mirror of it only below them
    assert len(seen) == 1 and seen[0].shape == (1, 512, 512, 3)
    np.testing.assert_array_equal(seen[0][0, 320:330], seen[0][0, 318:308:-1])  # padding: mirrored rows
    seen.clear()
    r = water_probability(photo, predict, settings=SegmentSettings(upscale_small=False))
    assert r.levels == [(320, 200)] and r.mask.shape == (200, 320)
    np.testing.assert_array_equal(seen[0][0, :200, :320], photo)


def test_patches_cover_with_half_overlap():
    for n in (512, 513, 1000, 2016, 4032):
        xs = patch_origins(n, 512, 256)
        assert xs[0] == 0 and xs[-1] + 512 == max(n, 512)
        assert all(0 < b - a <= 256 for a, b in zip(xs, xs[1:]))
    assert patch_origins(300, 512, 256) == [0]


@pytest.mark.parametrize("shape", [(200, 300), (700, 1300), (1500, 900)])
@pytest.mark.parametrize("c", [0.0, 0.3, 1.0])
def test_constant_model_gives_constant_mask_of_photo_size(shape, c):
    rng = np.random.default_rng(0)
    photo = rng.integers(0, 256, (*shape, 3), dtype=np.uint8)
    r = water_probability(photo, const(c))
    assert r.mask.shape == shape and r.mask.dtype == np.uint8
    assert int(r.mask.max()) - int(r.mask.min()) <= 1
    assert abs(int(r.mask[0, 0]) - round(float(sharpen(np.float32(c), SegmentSettings().gf_gain)) * 255)) <= 1


def test_only_changed_patches_are_segmented_again():
    # A constant model changes nothing after the first refinement: levels 2+ segment nothing.
    photo = np.zeros((1600, 2400, 3), np.uint8)
    r = water_probability(photo, const(0.6))
    assert [t for t, _ in r.patches[:2]] == [r.patches[0][1], r.patches[1][1]]
    assert all(t == 0 for t, _ in r.patches[2:])


def test_min_changed_skips_patches_with_few_changed_pixels():
    # Level 1 raises one small square above the threshold: with the paper's rule (1 pixel)
    # the level-2 patches holding it are segmented again; with a larger minimum, none are.
    def predict(batch):
        out = np.zeros(batch.shape[:3], np.float32)
        out[batch[..., 0] > 200] = 1.0
        return out

    photo = np.zeros((1600, 2400, 3), np.uint8)
    photo[800:812, 1200:1212] = 255  # too small to survive at level 0, seen at level 1
    lit = water_probability(photo, predict)
    fast = water_probability(photo, predict, settings=SegmentSettings(min_changed=400))
    assert lit.patches[2][0] > 0 and fast.patches[2][0] == 0


def test_maximum_over_levels_and_patches():
    # A model that sees water only at the coarsest level (patch mostly padding-free and
    # dark): the maximum keeps it at every finer level.
    calls = []

    def predict(batch):
        calls.append(len(batch))
        return np.full(batch.shape[:3], 0.9 if len(calls) == 1 else 0.1, np.float32)

    r = water_probability(np.zeros((1200, 1800, 3), np.uint8), predict)
    assert abs(int(np.median(r.mask)) - round(float(sharpen(np.float32(0.9), 8.0)) * 255)) <= 1


def test_water_region_follows_the_photo():
    # The model says "water" where the patch is blue: the mask must find the lower half.
    photo = np.zeros((1100, 1700, 3), np.uint8)
    photo[:600] = (200, 200, 200)
    photo[600:] = (20, 60, 200)

    def predict(batch):
        return (batch[..., 2].astype(np.float32) > 150) & (batch[..., 0] < 100)

    r = water_probability(photo, lambda b: predict(b).astype(np.float32))
    assert r.mask[:590].max() < 30 and r.mask[610:].min() > 225


def _edge_photo(h=120, w=200, x_edge=100):
    rng = np.random.default_rng(1)
    photo = np.full((h, w, 3), 50, np.uint8)
    photo[:, x_edge:] = 200
    photo = np.clip(photo + rng.normal(0, 2, photo.shape), 0, 255).astype(np.uint8)
    return photo


def _max_step(row):
    d = np.diff(row.astype(np.float64))
    return float(d.max()), int(d.argmax()) + 1


@pytest.mark.parametrize("offset", [0, 4])
def test_guided_filter_snaps_a_blurred_mask_to_a_sharp_edge(offset):
    import cv2

    photo = _edge_photo()
    sharp = np.zeros(photo.shape[:2], np.float32)
    sharp[:, 100 + offset:] = 1  # the mask's edge may also sit a few pixels off the photo's
    blurred = cv2.GaussianBlur(sharp, (0, 0), 6)
    assert _max_step(blurred[60])[0] < 0.08
    out = guided_upscale(blurred, photo, radius=8, eps=5e-4)
    step, at = _max_step(out[60])
    assert step > 0.45 and at == 100, (step, at)  # one big jump, exactly at the photo's edge
    assert abs(int(np.argmax(out[60] > 0.5)) - 100) <= 1
    assert out[:, :90].max() < 0.1 and out[:, 112 + offset:].min() > 0.9


def test_guided_filter_upscales_a_low_resolution_mask():
    import cv2

    photo = _edge_photo(480, 800, 403)
    low = np.zeros((120, 200), np.float32)
    low[:, 101:] = 1
    low = cv2.GaussianBlur(low, (0, 0), 2)
    out = guided_upscale(low, photo, radius=4, eps=5e-4)
    assert out.shape == (480, 800)
    step, at = _max_step(out[240])
    assert step > 0.45 and at == 403, (step, at)


def test_tiled_guided_filter_equals_untiled():
    rng = np.random.default_rng(2)
    photo = rng.integers(0, 256, (300, 420, 3), dtype=np.uint8)
    prob = rng.random((75, 105)).astype(np.float32)
    a = guided_upscale(prob, photo, tile=4096)
    b = guided_upscale(prob, photo, tile=64)
    np.testing.assert_allclose(a, b, atol=2e-4)


def test_bad_photo_is_rejected():
    with pytest.raises(ValueError):
        water_probability(np.zeros((10, 10), np.uint8), const(0.5))


#: Stated bound for a 16000x9000 photo (photo 432 MB + uint8 mask 144 MB + pyramid and tiles).
MEMORY_BOUND_16K_MB = 1500


@pytest.mark.slow
def test_16000x9000_within_memory_bound():
    code = textwrap.dedent("""
        import json, resource, sys, time
        import numpy as np
        from stillwave.segment.infer import water_probability
        H, W = 9000, 16000
        photo = np.empty((H, W, 3), np.uint8)
        photo[...] = (np.arange(W, dtype=np.uint16) % 128).astype(np.uint8)[None, :, None]
        photo[H // 2:, :, 2] = 250  # the "water": blue lower half
        def predict(b):
            return (b[..., 2] > 200).astype(np.float32)
        t = time.time()
        r = water_probability(photo, predict)
        ok = r.mask.shape == (H, W) and r.mask[:H // 2 - 200].max() < 20 and r.mask[H // 2 + 200:].min() > 235
        # VmHWM, this process's own peak: Linux carries ru_maxrss over exec, so a child of a
        # large pytest worker would report the worker's size (seen: 1625 MB in the full suite).
        peak = [int(l.split()[1]) / 1024 for l in open("/proc/self/status") if l.startswith("VmHWM:")]
        peak = peak[0] if peak else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps({"ok": bool(ok), "seconds": time.time() - t, "peak_mb": peak}))
    """)
    import os
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(p) for p in sys.path if p]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["ok"], res
    assert res["peak_mb"] < MEMORY_BOUND_16K_MB, res
