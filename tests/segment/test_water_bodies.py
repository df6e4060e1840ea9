"""Several separate water bodies in one photo: a lake and a pond keep their own mask
components through the segmentation (nothing keeps only the largest), and the renderer animates
both: one water plane and one parameter set for all of them, each body's walls (the land just
above it in its column) reflected in it."""

from __future__ import annotations

import cv2
import numpy as np

from stillwave.masks import is_water
from stillwave.segment.infer import water_probability


def _two_bodies(h=900, w=1400):
    """Sky, a far lake (rows h/3..h/2), a strip of land, a near pond (rows 2h/3..8h/9, columns
    3w/14..9w/14), at 900x1400: lake rows 300-450, pond rows 600-800, columns 300-900."""
    photo = np.full((h, w, 3), (190, 200, 210), np.uint8)
    photo[h * 5 // 18 :] = (60, 110, 40)  # land
    photo[h // 3 : h // 2] = (20, 60, 200)  # lake
    photo[h * 2 // 3 : h * 8 // 9, w * 3 // 14 : w * 9 // 14] = (25, 70, 190)  # pond
    truth = np.zeros((h, w), bool)
    truth[h // 3 : h // 2] = True
    truth[h * 2 // 3 : h * 8 // 9, w * 3 // 14 : w * 9 // 14] = True
    return photo, truth


def _blue(batch):
    return ((batch[..., 2] > 150) & (batch[..., 0] < 100)).astype(np.float32)


def test_both_water_bodies_keep_their_own_component():
    photo, truth = _two_bodies()
    m = is_water(water_probability(photo, _blue).mask)
    n, lab = cv2.connectedComponents(m.astype(np.uint8), connectivity=8)
    assert n - 1 == 2, f"{n - 1} water components, expected the lake and the pond"
    lake, pond = lab[375, 700], lab[700, 600]
    assert lake and pond and lake != pond
    for comp, rows, cols in ((lake, slice(300, 450), slice(0, None)), (pond, slice(600, 800), slice(300, 900))):
        inside = (lab[rows, cols] == comp).mean()
        assert inside > 0.97, inside
    iou = (m & truth).sum() / (m | truth).sum()
    assert iou > 0.97


def test_the_renderer_animates_both_bodies_and_reflects_each_ones_shore():
    from stillwave.params import Params
    from stillwave.render import RenderSettings, SceneImages, render_frame
    from stillwave.render.camera import NO_BOUNDARY, boundary_map

    photo, truth = _two_bodies(180, 280)  # lake rows 60-89, pond rows 120-159, columns 60-179
    mask = truth.astype(np.uint8) * 255
    b = boundary_map(mask)
    # in the pond's columns, the land between the lake and the pond is the pond's wall ...
    pond_wall, lake_wall = b[119, 100], b[59, 100]
    assert pond_wall != NO_BOUNDARY and lake_wall != NO_BOUNDARY and pond_wall != lake_wall
    assert np.all(b[90:120, 70:170] == pond_wall)
    # ... and everything above the lake (sky, far shore) is the lake's, in every column
    assert np.all(b[:60, 100] == lake_wall) and np.all(b[:60, 10] == b[59, 10])
    # beside the pond, the land below the lake has no water below it: no wall
    assert np.all(b[90:, 10] == NO_BOUNDARY)
    refl = photo.copy()
    p = Params(angle=86.0, height=4.0, fov=55.0, windspeed=5.0)
    st = RenderSettings(grid=64, march_steps=8)
    imgs = SceneImages.from_arrays(photo, mask, refl)
    f0 = render_frame(imgs, p, 0.0, size=(280, 180), settings=st).astype(int)
    f1 = render_frame(imgs, p, 1.0, size=(280, 180), settings=st).astype(int)
    moving = np.abs(f0 - f1).max(-1) > 2
    assert moving[60:90].mean() > 0.2 and moving[120:160, 60:180].mean() > 0.2  # both bodies move
    assert not moving[~truth].any()
    dry = ~truth
    assert np.array_equal(f0[dry], photo[dry].astype(int))  # the land is the photo


def test_an_unsure_blob_apart_from_the_water_is_dropped_with_its_halo():
    """A soft grey 'water' blob in the sky (the bundled example's, never above 214/255) is not a
    second water body: it goes, soft edge and all, while a pond the network is sure of stays."""
    from stillwave.segment.infer import drop_unsure_bodies

    photo, truth = _two_bodies(300, 400)  # lake rows 100-149, pond rows 200-266, columns 85-257
    mask = (truth * 255).astype(np.uint8)
    yy, xx = np.mgrid[:300, :400]
    blob = np.clip(200 - 5.0 * np.hypot(yy - 30, xx - 60), 0, None).astype(np.uint8)  # peak 200, soft edge
    mask = np.maximum(mask, blob)
    out = drop_unsure_bodies(mask)
    assert out[:90].max() == 0  # the blob and its halo are gone, to the last soft pixel
    np.testing.assert_array_equal(out[90:], mask[90:])  # the lake and the pond untouched
    sure = mask.copy()
    sure[25:35, 55:65] = 250  # the same blob, sure of itself in its middle: a body of its own
    assert (drop_unsure_bodies(sure) == sure).all()
    lone = np.where(yy < 90, blob, 0).astype(np.uint8)  # an unsure blob that is the only water stays
    assert (drop_unsure_bodies(lone) == lone).all()
    # a big mask is judged on a reduced copy (here by 3): the same verdicts
    small = drop_unsure_bodies(mask, max_pixels=300 * 400 // 8)
    assert small[:90].max() == 0
    np.testing.assert_array_equal(small[90:], mask[90:])
    assert (drop_unsure_bodies(sure, max_pixels=300 * 400 // 8) == sure).all()
