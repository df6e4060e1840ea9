"""The mask's soft values are confined to the water's own edge (infer.confine_soft_edge): a faint
probability far from any water is not drawn as a veil of water (the bundled example's sky)."""

from __future__ import annotations

import cv2
import numpy as np

from stillwave.segment.infer import confine_soft_edge, water_probability
from stillwave.segment.settings import SegmentSettings


def _mask():
    m = np.zeros((300, 400), np.uint8)
    m[200:] = 255  # the lake
    # its soft edge: a ramp over 12 rows above it
    for i in range(12):
        m[199 - i] = 255 - 20 * (i + 1)
    m[40:90, 50:150] = 60  # a faint blob in the sky, 110+ px from the lake
    return m


def test_a_faint_blob_far_from_the_water_is_removed_and_the_edge_kept():
    m = _mask()
    before = m.copy()
    out = confine_soft_edge(m, 24.0)
    assert out[40:90, 50:150].max() == 0
    np.testing.assert_array_equal(out[188:], before[188:])  # the edge and the lake untouched
    np.testing.assert_array_equal(out >= 128, before >= 128)  # what every IoU counts never changes


def test_nothing_changes_within_the_band_or_without_water():
    m = _mask()
    m[150:170, 300:320] = 90  # 30 px above the lake's soft edge, within a 64-px band
    out = confine_soft_edge(m.copy(), 64.0)
    assert out[150:170, 300:320].min() == 90
    none = np.full((50, 60), 40, np.uint8)
    np.testing.assert_array_equal(confine_soft_edge(none.copy(), 24.0), none)
    np.testing.assert_array_equal(confine_soft_edge(m.copy(), 0.0), m)


def test_cells_and_tiles_give_the_exact_distance_rule_within_a_cell():
    rng = np.random.default_rng(0)
    m = (rng.random((700, 900)) < 0.0005).astype(np.uint8) * 255
    m = np.maximum(m, rng.integers(0, 100, m.shape).astype(np.uint8))
    band = 40.0
    out = confine_soft_edge(m.copy(), band, tile_rows=128)
    d = cv2.distanceTransform((m < 128).astype(np.uint8), cv2.DIST_L2, 5)
    f = int(band // 8)
    assert (out[d <= band] == m[d <= band]).all()  # nothing within the band is touched
    assert (out[d > band + 3 * f] == 0).all()  # nothing soft beyond band + a cell's slack is left


def test_the_framework_applies_it():
    """water_probability with soft_band 0 keeps the faint values the default removes."""
    h, w = 256, 320
    photo = np.full((h, w, 3), 200, np.uint8)

    def predict(batch):
        out = np.zeros(batch.shape[:3], np.float32)
        out[:, 180:, :] = 1.0
        out[:, 20:60, 20:80] = 0.25  # a faint "water" patch in the sky of every patch
        return out

    keep = water_probability(photo, predict, settings=SegmentSettings(patch=256, soft_band=0.0, gf_gain=0.0)).mask
    conf = water_probability(photo, predict, settings=SegmentSettings(patch=256, gf_gain=0.0)).mask
    assert keep[20:60, 20:80].max() > 20
    assert conf[20:60, 20:80].max() == 0
    np.testing.assert_array_equal(keep >= 128, conf >= 128)
