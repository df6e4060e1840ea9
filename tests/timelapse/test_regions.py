"""The region-aware colour transfer (--transfer regions): the water follows the reference's
water, not its sky, and a reference without water gives the water the sky's change."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from stillwave.animation import example_photo
from stillwave.io import load_photo
from stillwave.masks import is_water


def _lab_mean(img, sel):
    import cv2

    lab = cv2.cvtColor(img, cv2.COLOR_RGB2LAB).astype(np.float64)
    lab[..., 0] *= 100 / 255
    lab[..., 1:] -= 128
    return lab[sel].mean(0)


@pytest.fixture(scope="module")
def lake():
    from stillwave.segment.build import build_water
    from stillwave.segment.infer import segment_water

    photo = np.asarray(Image.fromarray(load_photo(example_photo())).resize((512, 320), Image.LANCZOS))
    net = build_water()
    return photo, segment_water(photo, net=net).mask, net


def test_the_water_follows_the_references_water_not_its_sky(lake):
    from stillwave.segment.scenecheck import CLASS_NAMES, class_labels
    from stillwave.timelapse.regions import region_map
    from stillwave.timelapse.transfer import linear_map

    photo, mask, net = lake
    water = is_water(mask)
    sky = (class_labels(photo, net) == CLASS_NAMES.index("sky")) & ~water
    assert sky.mean() > 0.3 and water.mean() > 0.2
    # the reference: the same lake, its sky turned orange and its water teal
    ref = photo.astype(np.float64)
    ref[sky] = ref[sky] * 0.3 + np.array([240, 140, 50]) * 0.7
    ref[water] = ref[water] * 0.3 + np.array([30, 120, 120]) * 0.7
    ref = np.clip(ref, 0, 255).astype(np.uint8)
    ours = region_map(photo, mask, ref, net=net)(photo)
    glob = linear_map(photo, ref)(photo)
    target = _lab_mean(ref, water)
    d_regions = np.linalg.norm(_lab_mean(ours, water) - target)
    d_global = np.linalg.norm(_lab_mean(glob, water) - target)
    assert d_regions < 5 and d_regions < d_global / 2, (d_regions, d_global)
    assert np.linalg.norm(_lab_mean(ours, sky) - _lab_mean(ref, sky)) < 5


def test_a_reference_without_water_gives_the_water_the_skys_change(lake):
    from stillwave.timelapse.regions import region_map

    from stillwave.timelapse.regions import _reference_masks

    photo, mask, net = lake
    # the lake's sky alone (the top 40 %, no water), turned to a dusk orange
    ref = np.clip(photo[: int(0.4 * photo.shape[0])] * 0.4 + np.array([240, 120, 60]) * 0.6, 0, 255).astype(np.uint8)
    assert not _reference_masks(ref, net)["water"].any()
    out = region_map(photo, mask, ref, net=net)(photo)
    water = is_water(mask)
    change = _lab_mean(out, water) - _lab_mean(photo, water)
    assert change[1] > 3  # the water warms towards the sky's red, as a mirror of that sky would
