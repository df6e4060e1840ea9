"""The detail term at the shown scale (fit/finedetail.py)."""

import numpy as np
import pytest

from stillwave.fit.energy import FINE_SHARE, Energy, detail_term
from stillwave.fit.finedetail import FINE_GRID, FineDetail, pick_windows
from stillwave.fit.search import make_energy
from stillwave.fit.settings import FitSettings
from stillwave.masks import WATER_THRESHOLD
from stillwave.params import Params

#: a calm lake seen from a few metres up, the kind the search used to turn into a storm
CALM = Params(windspeed=3.0, winddir=30.0, choppiness=0.5, height=8.0, angle=84.0, fov=50.0,
              oc_r=0.06, oc_g=0.12, oc_b=0.16, sh0_r=1.3, sh0_g=1.5, sh0_b=1.8, patch_size=500.0)


def test_pick_windows_lie_in_the_water():
    m = np.zeros((200, 300), np.uint8)
    m[90:, :] = 255
    m[150:170, 40:60] = 0  # a post standing in the water
    wins = pick_windows(m, 64, 3)
    assert 1 <= len(wins) <= 3
    rows = []
    for x, y in wins:
        assert 0 <= x <= 300 - 64 and 90 - 7 <= y <= 200 - 64
        assert (m[y : y + 64, x : x + 64] >= WATER_THRESHOLD).mean() >= 0.9
        rows.append(y)
    assert rows == sorted(rows)  # at increasing quantiles of the water's rows
    assert pick_windows(m[:50, :50], 64, 3) == []  # too small for a window
    assert pick_windows(np.zeros((200, 300), np.uint8), 64, 3) == []  # no water


def test_render_windows_equals_one_render_per_window():
    from stillwave.fit.synthetic import procedural_backdrop, synthetic_scene
    from stillwave.render import RenderSettings, render_batch, render_windows

    images = synthetic_scene(CALM, procedural_backdrop(320, 240, 2), grid=128)[0]
    wins = [(0.1, 0.35, 0.3, 0.65), (0.5, 0.7, 0.7, 0.95)]  # the first shows the shore: its backdrop matters
    ps = [CALM, CALM.replace(windspeed=12.0, choppiness=1.5)]
    st = RenderSettings(grid=256, seed=3)
    both = render_windows(images, ps, 1.5, windows=wins, size=(40, 40), settings=st)
    for k, w in enumerate(wins):
        np.testing.assert_array_equal(both[k], render_batch(images, ps, 1.5, size=(40, 40), window=w, settings=st))


@pytest.fixture(scope="module")
def calm_photo():
    """A 480 x 360 'photo' of CALM rendered as the video renders (512² grid), other waves than the search's."""
    from stillwave.fit.synthetic import procedural_backdrop, synthetic_scene

    return synthetic_scene(CALM, procedural_backdrop(480, 360, 3), grid=512)[0]


def test_fine_detail_is_small_for_the_photos_own_sea_and_large_for_a_mirror(calm_photo):
    """The windows' statistic at the photo's own resolution: a set rendered like the photo (other
    waves) scores near 0, a flat mirror (whose reflection lacks the photo's ripples) far above.
    (A storm is not separated at this scale on this scene: 0.11 against the truth's 0.14, measured;
    its excess detail shows at the crop's coarser scales, which the coarse half of the term sees.)"""
    fd = FineDetail(calm_photo, seed=0, time=0.0)
    assert fd.active and fd.settings.grid == FINE_GRID
    assert [lv.images.size for lv in fd.levels] == [(480, 360)]  # the photo's own resolution (no video level)
    mirror = CALM.replace(windspeed=1.5, choppiness=0.0)
    d = detail_term(fd.grads([CALM, mirror]), fd.target)
    assert d[0] < 0.25, d
    assert d[1] > d[0] + 0.2, d


def test_the_fits_energies_measure_fine_detail_and_refuse_to_score_without_it(calm_photo, backbone):
    assert FitSettings().fine_share == FINE_SHARE == 1.0
    e = make_energy(calm_photo, "cheap", FitSettings(), backbone)
    assert e.fine is not None
    frames, solved = e.render_solved([CALM, CALM.replace(windspeed=20.0)])
    with pytest.raises(ValueError, match="fine-detail"):
        e.score(frames)
    t = e.score(frames, e.fine_grads(solved))
    np.testing.assert_allclose(t.energy, t.dists + t.hist + e.detail_weight * t.detail)
    # the same through __call__ (colours solved inside), and off when asked or without the detail term
    np.testing.assert_allclose(e([CALM, CALM.replace(windspeed=20.0)], solve=True).energy, t.energy, rtol=1e-6)
    assert make_energy(calm_photo, "cheap", FitSettings(fine_share=0.0), backbone).fine is None
    assert Energy(calm_photo, "cheap", backbone=backbone).fine is None  # the library's default: the crop alone
    assert Energy(calm_photo, "cheap", backbone=backbone, detail=0.0, fine_share=1.0).fine is None
    with pytest.raises(ValueError, match="fine_share"):
        Energy(calm_photo, "cheap", backbone=backbone, fine_share=1.5)


def test_a_big_photo_is_also_measured_at_the_videos_1080_lines():
    from stillwave.fit.synthetic import procedural_backdrop
    from stillwave.render import SceneImages

    photo = procedural_backdrop(2400, 1800, 4)
    mask = np.zeros((1800, 2400), np.uint8)
    mask[900:] = 255
    fd = FineDetail(SceneImages.from_arrays(photo, mask), seed=0, time=0.0)
    assert [lv.images.size for lv in fd.levels] == [(2400, 1800), (1440, 1080)]
    assert fd.target.shape == (4,) and np.all(fd.target > 0)
    for lv in fd.levels:  # every window lies in the water of its own level
        for (x0, y0, x1, y1), water in zip(lv.windows, lv.water):
            assert y0 >= 0.5 - 0.01 and water.mean() >= 0.9


def test_fine_share_weighs_the_windows_against_the_crop(calm_photo, backbone):
    """detail = (1 - s) crop + s windows: s = 0 is the crop's term alone, s = 1 the windows' alone."""
    ps = [CALM, CALM.replace(windspeed=20.0, choppiness=2.5)]
    crop = Energy(calm_photo, "full", backbone=backbone)
    fr, solved = crop.render_solved(ps)
    d_crop = crop.score(fr).detail
    whole = Energy(calm_photo, "full", backbone=backbone, fine_share=1.0)
    d_fine = detail_term(whole.fine_grads(solved), whole.fine.target)
    np.testing.assert_allclose(whole.score(fr, whole.fine_grads(solved)).detail, d_fine, rtol=1e-9)
    half = Energy(calm_photo, "full", backbone=backbone, fine_share=0.25)
    np.testing.assert_allclose(half.score(fr, half.fine_grads(solved)).detail, 0.75 * d_crop + 0.25 * d_fine, rtol=1e-9)
    assert Energy(calm_photo, "full", backbone=backbone, fine_share=0.0).fine is None
