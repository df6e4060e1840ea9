"""The renderer's contract: flat mirror, horizon, compositing, batches, windows, golden images."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from stillwave.params import Params
from stillwave.render import RenderSettings, SceneImages, render_batch, render_components, render_frame
from stillwave.render.camera import Camera, boundary_map


GOLDEN = Path(__file__).parent / "golden"
FAILURES = Path(__file__).resolve().parents[1] / "_failures"
#: golden images compare the water only (the land is the photo, tested exactly below and in
#: test_non_water_and_sky_pixels_keep_the_photo): a water pixel fails past 8 levels (3% of full
#: scale), at most 0.5% of the water may fail, and the mean difference over the water stays under
#: half a level. (Was three.js's rule over the whole frame: 25 levels, 1% of all pixels, i.e. ~1.8%
#: of the water could be anything.) Measured when tightened: 0.27% of the water past 8 levels on
#: "rough", mean 0.23; 0 and 0.01 on the others.
PIXEL_THRESHOLD = 8
MAX_FAILING = 0.005
MAX_MEAN_DIFF = 0.5


@pytest.fixture(scope="module")
def scene(make_synthetic_scene):
    photo, mask, refl = make_synthetic_scene(128, 80, shore=0.45)
    return SceneImages.from_arrays(photo, mask, refl)


P = Params(windspeed=6.0, winddir=60.0, choppiness=1.0, height=6.0, angle=86.0, fov=55.0, patch_size=256.0)


def test_flat_water_is_a_mirror_of_the_texture(scene):
    c = render_components(scene, P, 0.0, size=scene.size, settings=RenderSettings(grid=64, amplitude=0.0))
    water = scene.mask >= 255
    t = np.round(c.tex * 255)
    assert np.abs(t[water] - scene.reflection[water]).max() <= 1.0
    # the surface normal is straight up: Fresnel follows the view ray's elevation only
    cam = Camera.from_params(P, scene.aspect)
    v = (np.arange(scene.size[1]) + 0.5) / scene.size[1]
    d = cam.rays(np.full_like(v, 0.5), v)
    j = np.where(water[:, 64])[0]
    from stillwave.render.kernel import fresnel

    expect = np.array([fresnel(-d[k, 1], 0) for k in j])
    np.testing.assert_allclose(c.fresnel[j, 64], expect, atol=1e-5)


def test_no_nans_and_deterministic(scene):
    a = render_components(scene, P, 1.3, size=(64, 40))
    for f in (a.tex, a.sh_basis, a.fresnel, a.alpha):
        assert np.isfinite(f).all()
    b = render_frame(scene, P, 1.3, size=(64, 40))
    assert np.array_equal(b, render_frame(scene, P, 1.3, size=(64, 40)))


def test_non_water_and_sky_pixels_keep_the_photo(scene, make_synthetic_scene):
    img = render_frame(scene, P, 0.5)
    dry = scene.mask == 0
    assert np.array_equal(img[dry], scene.photo[dry])
    # a camera looking up: every ray is above the horizon, so no water is drawn at all
    up = P.replace(angle=105.0, fov=45.0)
    photo, mask, refl = make_synthetic_scene(128, 80, shore=0.1)
    s2 = SceneImages.from_arrays(photo, mask, refl)
    cam = Camera.from_params(up, s2.aspect)
    hv = cam.horizon_v()
    img2 = render_frame(s2, up, 0.5)
    rows = int(np.floor(hv * 80)) - 1
    assert np.array_equal(img2[:rows], photo[:rows])


def test_water_moves_and_the_loop_closes(scene):
    st = RenderSettings(grid=128, loop_seconds=4.0)
    f0 = render_frame(scene, P, 0.0, settings=st)
    f1 = render_frame(scene, P, 1.0, settings=st)
    f4 = render_frame(scene, P, 4.0, settings=st)
    water = scene.mask == 255
    assert np.abs(f0[water].astype(int) - f1[water]).mean() > 1.0
    assert np.abs(f0.astype(int) - f4).max() <= 1


def test_batch_equals_single_frames(scene):
    ps = [P, P.replace(windspeed=12.0, choppiness=2.0), P.replace(height=30.0, fov=80.0, oc_b=0.9)]
    st = RenderSettings(grid=64)
    b = render_batch(scene, ps, 0.25, size=(48, 32), settings=st)
    for i, p in enumerate(ps):
        assert np.array_equal(b[i], render_frame(scene, p, 0.25, size=(48, 32), settings=st))


def test_window_is_the_full_cameras_crop(scene):
    st = RenderSettings(grid=64)
    full = render_frame(scene, P, 0.5, size=(128, 80), settings=st)
    win = (0.25, 0.5, 0.75, 1.0)
    crop = render_frame(scene, P, 0.5, size=(64, 40), window=win, settings=st)
    assert np.abs(crop.astype(int) - full[40:80, 32:96]).max() <= 1


def test_components_reproduce_the_image(scene):
    st = RenderSettings(grid=64)
    c = render_components(scene, P, 0.5, size=(64, 40), settings=st)
    img = render_frame(scene, P, 0.5, size=(64, 40), settings=st)
    assert np.abs(np.round(c.shade(P) * 255) - img).max() <= 1


def test_walls_reflect_the_shore():
    """Calm water right below a tall dark wall reflects the wall, not the sky (paper §5)."""
    h, w = 80, 64
    photo = np.full((h, w, 3), 220, np.uint8)  # bright sky
    photo[20:40] = 20  # a dark wall standing on the shore at row 40
    mask = np.zeros((h, w), np.uint8)
    mask[40:] = 255
    tex = photo.copy()
    tex[40:60] = 20  # its mirror image
    tex[60:] = 220
    s = SceneImages.from_arrays(photo, mask, tex)
    p = Params(windspeed=2.0, choppiness=0.0, height=2.0, angle=88.0, fov=50.0, patch_size=256.0)
    c = render_components(s, p, 0.0, size=(w, h), settings=RenderSettings(grid=64, amplitude=0.3))
    assert c.tex[42:50, :, 0].mean() < 0.3  # the wall's reflection
    assert c.tex[70:, :, 0].mean() > 0.6  # farther down the mirror shows the sky again


def test_boundary_map_marks_the_footing():
    m = np.zeros((6, 3), np.uint8)
    m[3:] = 255
    b = boundary_map(m)
    assert np.all(b[3:] == 9.0)
    np.testing.assert_allclose(b[:3], 1 - 2 * 3 / 6)


@pytest.mark.parametrize(
    "name,params,t,spectrum",
    [
        ("calm", P.replace(windspeed=2.5, choppiness=0.5), 0.0, "elfouhaily"),
        ("rough", P.replace(windspeed=14.0, choppiness=2.0, height=20.0), 1.5, "elfouhaily"),
        ("phillips", P.replace(windspeed=8.0), 0.5, "phillips"),
    ],
)
def test_golden_images(scene, regen_golden, name, params, t, spectrum):
    img = render_frame(scene, params, t, settings=RenderSettings(grid=128, spectrum=spectrum))
    path = GOLDEN / f"{name}.png"
    if regen_golden or not path.exists():
        GOLDEN.mkdir(exist_ok=True)
        Image.fromarray(img).save(path)
        if not regen_golden:
            pytest.fail(f"golden image {path} was missing and has been written; rerun")
        return
    ref = np.asarray(Image.open(path).convert("RGB"))
    diff = np.abs(img.astype(int) - ref).max(axis=2)
    water = scene.mask > 0
    assert np.array_equal(img[~water], ref[~water])  # the land: the photo, bit for bit
    failing = float((diff[water] > PIXEL_THRESHOLD).mean())
    mean_diff = float(diff[water].mean())
    if failing > MAX_FAILING or mean_diff > MAX_MEAN_DIFF:
        FAILURES.mkdir(exist_ok=True)
        Image.fromarray(np.concatenate([ref, img, np.repeat(np.clip(diff * 4, 0, 255).astype(np.uint8)[..., None], 3, 2)], 1)).save(
            FAILURES / f"golden-{name}.png"
        )
    assert failing <= MAX_FAILING, f"{failing:.2%} of the water differs from {path} (diff in {FAILURES})"
    assert mean_diff <= MAX_MEAN_DIFF, f"water differs from {path} by {mean_diff:.2f} levels on average (diff in {FAILURES})"


def test_water_coverage_sees_the_horizon(make_synthetic_scene):
    from stillwave.render import water_coverage

    photo, mask, refl = make_synthetic_scene(128, 80, shore=0.66)
    s = SceneImages.from_arrays(photo, mask, refl)
    assert water_coverage(s, Params(angle=85.0, fov=60.0)) == 1.0
    up = Params(angle=104.0, fov=48.0, height=40.0)  # horizon below the shoreline
    cov = water_coverage(s, up)
    assert 0.0 < cov < 1.0
    c = render_components(s, up, 0.0, size=s.size, settings=RenderSettings(grid=32))
    water = mask >= 128
    assert abs(float((c.alpha[water] > 0).mean()) - cov) < 0.05


def test_wall_reach_bounds_every_wall_foot(make_synthetic_scene):
    """The farthest foot wall_reach reports is never nearer than a foot the march can compute
    (any u inside a wall's column, its footing read from the march map)."""
    from stillwave.render.camera import MARCH_OFFSET
    from stillwave.render.kernel import FAR_WALL, wall_reach

    photo, mask, refl = make_synthetic_scene(96, 64, shore=0.5)
    mask[20:32, 40:60] = 0  # an island: walls with a second footing in those columns
    s = SceneImages.from_arrays(photo, mask, refl)
    rng = np.random.default_rng(3)
    ps = [Params.from_unit(rng.random(22)) for _ in range(24)]
    cams = np.stack([Camera.from_params(p, s.aspect).packed() for p in ps])
    reach = np.empty(len(ps))
    wall_reach(cams, s.footings, s.march.shape[1], reach)
    hgt, wid = s.march.shape
    ys, xs = np.nonzero((s.march < 0) & (-s.march.astype(np.float64) - MARCH_OFFSET <= 2.0))
    yb = -s.march[ys, xs].astype(np.float64) - MARCH_OFFSET
    for c, r in zip(cams, reach):
        u = (xs + rng.random(len(xs))) / wid
        a = (2 * u - 1) * c[1] * c[2]
        b = yb * c[1]
        wx, wy, wz = (c[3 + k] + a * c[9 + k] + b * c[6 + k] for k in range(3))
        below = wy < -1e-9
        d = np.where(below, c[0] / np.where(below, -wy, 1.0) * np.hypot(wx, wz), FAR_WALL)
        assert np.minimum(d, FAR_WALL).max() <= r
    assert (reach < FAR_WALL).any()  # the bound is not vacuous on this scene


def test_skipping_unreachable_walls_changes_no_pixel(make_synthetic_scene):
    """Rays that no wall can stop skip the march (kernel.reflect_lookup); with the skip disabled
    (an infinite reach) every frame is the same, bit for bit. Rough water seen from low cameras
    over a near shore: about 15% of the rays skip here (counted when the test was written)."""
    from stillwave.render.frames import _backdrop, _prepare, _window
    from stillwave.render.kernel import FRESNEL_MODES, N_COMPONENTS, SceneArrays, ShadeOptions, row_stride, shade_frames

    photo, mask, refl = make_synthetic_scene(96, 64, shore=0.7)
    s = SceneImages.from_arrays(photo, mask, refl)
    rng = np.random.default_rng(5)
    n = 12
    ps = [
        Params.from_unit(rng.random(22)).replace(windspeed=float(w), height=float(h), angle=float(a))
        for w, h, a in zip(rng.uniform(18, 30, n), rng.uniform(2, 4, n), rng.uniform(70, 92, n))
    ]
    st = RenderSettings(grid=64)
    win = (0.0, 0.6, 1.0, 1.0)
    batch, surfaces = _prepare(ps, 0.7, s, st)
    reach = batch.reaches
    assert reach.max() < 100.0  # every camera's walls are near: the bound can bite
    scene_arrays = SceneArrays(_window(win), s.march, s.reflection, _backdrop(s, win, 48, 48))
    opts = ShadeOptions(st.march_steps, FRESNEL_MODES[st.fresnel], 0.0, 0, row_stride(48))
    outs = []
    for rc in (reach, np.full_like(reach, np.inf)):
        out = np.empty((n, 48, 48, 3), np.uint8)
        shade_frames(
            batch._replace(reaches=rc), surfaces, scene_arrays, opts, out, np.empty((1, 1, 1, N_COMPONENTS), np.float32),
        )
        outs.append(out)
    np.testing.assert_array_equal(outs[0], outs[1])
    assert np.array_equal(outs[0], render_batch(s, ps, 0.7, size=(48, 48), window=win, settings=st))


def test_wall_footings_are_the_distinct_column_footing_pairs():
    """camera.wall_footings (two passes, O(K) memory) equals its definition on random masks with
    islands, where a column's footing can recur."""
    from stillwave.render.camera import MARCH_OFFSET, march_map, wall_footings

    rng = np.random.default_rng(0)
    for _ in range(20):
        m = (rng.random((40, 30)) < rng.random()).astype(np.uint8) * 255
        march = march_map(m)
        yb = -march.astype(np.float64) - MARCH_OFFSET
        ys, xs = np.nonzero((march < 0.0) & (yb <= 2.0))
        want = np.unique(np.stack([xs.astype(np.float64), yb[ys, xs]], axis=1), axis=0).reshape(-1, 2)
        got = wall_footings(march)
        np.testing.assert_array_equal(got[np.lexsort((got[:, 1], got[:, 0]))], want)


def test_reused_scratch_buffers_leave_no_trace(scene):
    """The spectra and pyramid buffers are kept between calls (render.scratch): a call in
    between with other sets, sizes and grids changes nothing, and returned frames are not shared."""
    rng = np.random.default_rng(9)
    a = [Params.from_unit(rng.random(22)) for _ in range(3)]
    b = [Params.from_unit(rng.random(22)) for _ in range(5)]
    st = RenderSettings(grid=64)
    first = render_batch(scene, a, 0.3, size=(32, 24), settings=st)
    other = render_batch(scene, b, 1.1, size=(32, 24), settings=st)
    render_batch(scene, b[:2], 0.2, size=(16, 16), settings=RenderSettings(grid=32))
    again = render_batch(scene, a, 0.3, size=(32, 24), settings=st)
    np.testing.assert_array_equal(first, again)
    assert not np.shares_memory(first, again) and not np.shares_memory(first, other)
