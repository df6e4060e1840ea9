"""The viewer in a real browser (Debian's chromium, SwiftShader WebGL2), against the offline renderer.

Tolerances (8-bit sRGB levels, over the water pixels of a 192x108 frame, grid 128, t = 1.3 s):
- full march (the reference mode): mean |viewer - offline| <= 0.25 and at most 0.5% of the
  water pixels differ by more than 8 levels in some channel (float32 on the GPU against float64:
  a march step or a mip sample can land the other side of a mask edge); measured: mean 0.003,
  max 1 level;
- precomputed collisions: mean <= 0.5 and at most 1.5% beyond 8 levels (the supplemental's
  approximation: 16 directions per 4x4 block); measured: mean 0.09, 0.13% beyond 8 levels
  (windspeed 9, choppiness 1.5: mean 0.32, 0.67%);
- the projected grid (2-pixel cells) instead of the per-pixel intersection: mean <= 2.0 and at
  most 5% beyond 8 levels (the mesh interpolates the displaced surface between vertices);
  measured: mean 0.65, 2.2% beyond 8 levels;
- outside the mask the photo is untouched: exactly equal.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from stillwave.params import params_from_json
from stillwave.viewer.build import ViewerSettings, build_viewer_html

from .scenes import TEST_PARAMS, synthetic_scene

pytestmark = pytest.mark.browser

W, H, GRID, T = 192, 108, 128, 1.3
FULL_TOL = (0.25, 0.005)
PRECOMPUTED_TOL = (0.5, 0.015)
GRID_TOL = (2.0, 0.05)


@pytest.fixture(scope="module")
def scene():
    return synthetic_scene(W, H)


@pytest.fixture(scope="module")
def page_path(scene, tmp_path_factory):
    ph, m, rf = scene
    p = tmp_path_factory.mktemp("viewer") / "viewer.html"
    p.write_text(build_viewer_html(ph, m, rf, TEST_PARAMS, ViewerSettings(grid=GRID)))
    return p


def _offline(scene, params, t, spectrum="elfouhaily", window=(0, 0, 1, 1)):
    from stillwave.render import RenderSettings, SceneImages, render_frame

    ph, m, rf = scene
    return render_frame(SceneImages.from_arrays(ph, m, rf), params, t, size=(W, H), window=window,
                        settings=RenderSettings(grid=GRID, spectrum=spectrum))


def _stats(a, b, water):
    d = np.abs(a.astype(int) - b.astype(int))
    return float(d[water].mean()), float((d.max(-1) > 8)[water].mean()), int(d[~water].max()) if (~water).any() else 0


def test_loads_clean_and_offline(page_path, open_page):
    vp = open_page(page_path)
    vp.frame(0.5)
    vp.eval("SW.setMode('full')")
    vp.frame(0.7)
    vp.eval("SW.setGeometry('grid')")
    vp.eval("SW.addBall(0.5, 0.8)")
    vp.frame(0.9)
    vp.eval("SW.setMode('precomputed')")
    vp.frame(1.1)
    assert vp.eval("SW.glError()") == 0
    assert vp.errors == []
    assert vp.info["width"] == W and vp.info["height"] == H
    # the page itself and nothing else: no network request, not even to data: or blob: hosts
    assert vp.requests == [vp.url]


def test_sliders_match_the_python_definition(page_path, open_page):
    from stillwave.params import PARAM_SPECS

    vp = open_page(page_path)
    dom = vp.eval("""() => [...document.querySelectorAll('#params input[type=range]')].map(
        (e) => ({name: e.name, min: Number(e.min), max: Number(e.max), def: Number(e.dataset.default), value: Number(e.value)}))""")
    assert sorted(d["name"] for d in dom) == sorted(s.name for s in PARAM_SPECS)  # grouped on the page
    by_name = {d["name"]: d for d in dom}
    for s in PARAM_SPECS:
        d = by_name[s.name]
        assert (d["min"], d["max"], d["def"]) == (s.lo, s.hi, s.default)
        assert d["value"] == pytest.approx(getattr(TEST_PARAMS, s.name))  # starts at the fitted values


def test_water_moves_and_the_rest_does_not(scene, page_path, open_page):
    ph, m, _ = scene
    vp = open_page(page_path)
    a, b = vp.frame(0.0), vp.frame(2.0)
    water = m >= 255
    land = m == 0
    assert np.abs(a.astype(int) - b.astype(int))[water].mean() > 2.0
    assert np.array_equal(a[land], b[land])
    assert np.array_equal(a[land], ph[land])
    # an exact loop: t = T equals t = 0
    assert np.array_equal(vp.frame(8.0), a)


@pytest.mark.parametrize("mode,tol", [("full", FULL_TOL), ("precomputed", PRECOMPUTED_TOL)])
def test_matches_the_offline_renderer(scene, page_path, open_page, mode, tol):
    vp = open_page(page_path)
    vp.eval(f"SW.setMode('{mode}')")
    got = vp.frame(T)
    ref = _offline(scene, TEST_PARAMS, T)
    mean, frac, land = _stats(got, ref, scene[1] >= 128)
    print(f"{mode}: mean |diff| {mean:.3f} levels, {100 * frac:.2f}% of water pixels > 8 levels")
    assert mean <= tol[0] and frac <= tol[1]
    assert land == 0


def test_projected_grid_matches_the_offline_renderer(scene, page_path, open_page):
    vp = open_page(page_path, "w=192&paused=1&mode=full&geometry=grid")
    got = vp.frame(T)
    mean, frac, land = _stats(got, _offline(scene, TEST_PARAMS, T), scene[1] >= 128)
    print(f"projected grid: mean |diff| {mean:.3f} levels, {100 * frac:.2f}% of water pixels > 8 levels")
    assert mean <= GRID_TOL[0] and frac <= GRID_TOL[1] and land == 0
    assert vp.errors == []


def test_zoomed_and_phillips_match_the_offline_renderer(scene, tmp_path, open_page):
    ph, m, rf = scene
    p = tmp_path / "v.html"
    params = TEST_PARAMS.replace(choppiness=2.0, windspeed=9.0, winddir=120.0)
    p.write_text(build_viewer_html(ph, m, rf, params, ViewerSettings(grid=GRID, spectrum="phillips")))
    vp = open_page(p, "w=192&paused=1&mode=full")
    window = (0.25, 0.4, 0.75, 0.9)
    vp.eval(f"SW.setWindow({list(window)})")
    got = vp.frame(T)
    ref = _offline(scene, params, T, spectrum="phillips", window=window)
    rows = np.floor((window[1] + (np.arange(H) + 0.5) / H * (window[3] - window[1])) * m.shape[0]).astype(int)
    cols = np.floor((window[0] + (np.arange(W) + 0.5) / W * (window[2] - window[0])) * m.shape[1]).astype(int)
    water_uv = m[rows][:, cols] >= 128
    mean, frac, _ = _stats(got, ref, water_uv)
    assert mean <= FULL_TOL[0] and frac <= FULL_TOL[1]


def test_slider_changes_the_image_and_exports(page_path, open_page):
    vp = open_page(page_path)
    before = vp.frame(1.0)
    vp.eval("""() => { const e = document.getElementById('p-windspeed'); e.value = '14'; e.dispatchEvent(new Event('input')); }""")
    after = vp.frame(1.0)
    assert np.abs(before.astype(int) - after.astype(int)).mean() > 1.0
    sets = params_from_json(json.loads(vp.eval("SW.exportJSON()")))  # what `stillwave render --params` reads
    assert len(sets) == 1 and sets[0].windspeed == 14.0
    assert sets[0].replace(windspeed=TEST_PARAMS.windspeed) == TEST_PARAMS
    # reset goes back to the fitted values
    vp.page.click("#reset")
    assert vp.eval("SW.getParams().windspeed") == TEST_PARAMS.windspeed
    assert np.array_equal(vp.frame(1.0), before)


def test_screenshot(page_path, open_page):
    import base64
    import io

    from PIL import Image

    vp = open_page(page_path)
    url = vp.eval("SW.screenshotDataURL()")
    assert url.startswith("data:image/png;base64,")
    im = Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1])))
    assert im.size == (W, H)
    with vp.page.expect_download() as dl:
        vp.page.click("#screenshot")
    assert dl.value.suggested_filename.endswith(".png")


def test_beach_ball_appears_and_is_reflected(scene, page_path, open_page):
    vp = open_page(page_path)
    vp.eval("SW.state.ballRefraction = false")
    base = vp.frame(1.0)
    assert vp.eval("SW.addBall(0.5, 0.7, 1.0, '#ffff00')")
    assert not vp.eval("SW.addBall(0.5, 0.2)")  # not on the water
    with_ball = vp.frame(1.0)
    vp.eval("SW.state.ballReflection = false")
    unreflected = vp.frame(1.0)
    vp.eval("SW.state.ballReflection = true")

    def changed(a, b):
        return np.abs(a.astype(int) - b.astype(int)).max(-1) > 12

    disk = changed(unreflected, base)            # the ball itself
    reflection = changed(with_ball, unreflected)  # what the reflection rays add
    assert disk.sum() > 10 and reflection.sum() > 5
    ys, xs = np.nonzero(disk)
    ry, rx = np.nonzero(reflection & ~disk)
    assert ry.mean() > ys.mean(), "the reflection lies below the ball"
    assert abs(rx.mean() - xs.mean()) < 0.5 * (xs.max() - xs.min() + 1)
    # the ball is yellow, and so is its reflection (darker)
    top = with_ball[disk].astype(int)
    assert (top[:, 0] + top[:, 1] - 2 * top[:, 2]).max() > 150
    # the ball rides the waves: its own pixels (no reflection, no refraction) move with time
    vp.eval("SW.state.ballReflection = false")
    disks = []
    for t in (1.0, 3.0):
        with_b = vp.frame(t)
        vp.eval("SW.state.balls[0].radius = 0.0001")
        without = vp.frame(t)
        vp.eval("SW.state.balls[0].radius = 1.0")
        disks.append(changed(with_b, without))
    assert disks[0].sum() > 10 and not np.array_equal(disks[0], disks[1])
    vp.eval("SW.state.ballReflection = true")
    # the radius control resizes the last ball
    small = vp.frame(1.0)
    vp.eval("""() => { const e = document.getElementById('ball-radius'); e.value = '2.5'; e.dispatchEvent(new Event('input')); }""")
    assert vp.eval("SW.state.balls[0].radius") == 2.5
    assert (np.abs(vp.frame(1.0).astype(int) - base).max(-1) > 12).sum() > (np.abs(small.astype(int) - base).max(-1) > 12).sum()
    # clicking on the water places a ball too
    vp.eval("SW.clearBalls()")
    vp.page.check("#place")
    box = vp.page.locator("#view").bounding_box()
    vp.page.mouse.click(box["x"] + 0.3 * box["width"], box["y"] + 0.8 * box["height"])
    assert vp.eval("SW.state.balls.length") == 1



def test_ball_count_is_the_shaders(page_path, open_page):
    """MAX_BALLS is named once (glsl/balls.glsl.js): the page keeps the newest MAX_BALLS balls and
    its water program's ball arrays have that size (the pipeline checks it when it compiles one)."""
    vp = open_page(page_path)
    n = vp.eval("SW_VIEWER.MAX_BALLS")
    assert n == vp.eval("SW_GLSL.MAX_BALLS") == 8
    for i in range(n + 2):
        assert vp.eval(f"SW.addBall({0.05 + 0.09 * i}, 0.8, 0.3)")
    assert vp.eval("SW.state.balls.length") == n
    assert vp.eval("SW.state.balls[0].x") == vp.eval("(() => { SW.clearBalls(); SW.addBall(0.23, 0.8, 0.3); return SW.state.balls[0].x; })()")
    for i in range(n + 2):
        vp.eval(f"SW.addBall({0.05 + 0.09 * i}, 0.8, 0.3)")
    vp.frame(1.0)
    assert vp.eval("SW.glError()") == 0
    assert vp.errors == []


def test_js_camera_matches_python(open_page, page_path):
    """The page's one camera helper (js/camera.js) against stillwave.render.camera.Camera: axes,
    tan(fov / 2), and where a ray through (u, v) meets the water plane (the balls' anchor)."""
    from stillwave.render.camera import Camera

    vp = open_page(page_path)
    aspect = W / H
    uv = [(0.5, 0.8), (0.1, 0.95), (0.9, 0.6), (0.37, 0.71)]
    for p in (TEST_PARAMS, TEST_PARAMS.replace(height=2.5, angle=70.0, fov=80.0)):
        got = vp.eval("""([p, aspect, uv]) => { const c = SW_VIEWER.camera(p, aspect);
            return { f: c.f, u: c.u, r: c.r, tanHalf: c.tanHalf, at: uv.map(([x, y]) => c.waterPoint(x, y)),
                     sky: c.waterPoint(0.5, 0.0) }; }""", [p.to_dict(), aspect, uv])
        cam = Camera.from_params(p, aspect)
        np.testing.assert_allclose(got["f"], cam.forward, rtol=0, atol=1e-12)
        np.testing.assert_allclose(got["u"], cam.up, rtol=0, atol=1e-12)
        np.testing.assert_allclose(got["r"], cam.right, rtol=0, atol=1e-12)
        assert got["tanHalf"] == pytest.approx(cam.tan_half, rel=1e-12)
        d = cam.rays(np.array([x for x, _ in uv]), np.array([y for _, y in uv]))
        t = p.height / -d[:, 1]
        np.testing.assert_allclose(got["at"], np.stack([t * d[:, 0], t * d[:, 2]], -1), rtol=1e-9, atol=1e-9)
        assert got["sky"] is None  # the top row looks above the horizon: no water there


def test_time_lapse(scene, tmp_path, open_page):
    ph, m, rf = scene
    dusk = TEST_PARAMS.replace(oc_r=0.5, oc_g=0.2, oc_b=0.1, sh0_r=1.9, sh0_g=1.0, sh0_b=0.6, height=7.0)
    third = TEST_PARAMS.replace(height=9.0)
    rf2 = (rf.astype(int) * np.array([1.0, 0.6, 0.4])).astype(np.uint8)
    p = tmp_path / "v.html"
    p.write_text(build_viewer_html([ph, ph, ph], m, [rf, rf2, rf], [TEST_PARAMS, dusk, third], ViewerSettings(grid=32)))
    vp = open_page(p)
    assert vp.eval("!document.getElementById('timelapse-box').hidden")
    a = vp.frame(1.0)
    vp.eval("SW.setTimelapse(0.5)")
    prm = vp.eval("SW.getParams()")
    assert prm["height"] == 7.0  # median of 6, 7, 9
    assert prm["oc_r"] == pytest.approx(0.5 * (TEST_PARAMS.oc_r + 0.5))
    b = vp.frame(1.0)
    vp.eval("SW.setTimelapse(1)")
    c = vp.frame(1.0)
    water = m >= 128
    da, dc = np.abs(b.astype(int) - a)[water].mean(), np.abs(c.astype(int) - a)[water].mean()
    assert 0 < da < dc


def test_page_derives_the_mask_and_boundary_map_exactly(scene, tmp_path, open_page):
    import base64

    from stillwave.render.camera import boundary_map

    ph, m, rf = scene
    soft = m.copy()
    soft[55:60] = np.arange(5, dtype=np.uint8)[:, None] * 50 + 20  # a soft edge
    soft[80:83, 20:40] = 0  # an island
    p = tmp_path / "v.html"
    p.write_text(build_viewer_html(ph, soft, rf, TEST_PARAMS, ViewerSettings(grid=16)))
    vp = open_page(p)
    got = vp.eval("SW.maskAndBoundary()")
    mask = np.frombuffer(base64.b64decode(got["mask"]), np.uint8).reshape(m.shape)
    bmap = np.frombuffer(base64.b64decode(got["boundary"]), np.float32).reshape(m.shape)
    assert np.array_equal(mask, soft)
    assert np.array_equal(bmap, boundary_map(soft))


def test_play_pause_and_zoom(scene, page_path, open_page):
    vp = open_page(page_path, "w=192")  # playing
    vp.page.wait_for_function("() => SW.state.time > 0.05")
    vp.page.click("#play")  # pause
    t = vp.eval("SW.state.time")
    vp.page.wait_for_timeout(300)
    assert vp.eval("SW.state.time") == t
    vp.eval("SW.setMode('precomputed')")
    full = vp.frame(1.0)
    # wheel zoom about the canvas centre refreshes the precompute and matches the offline window
    box = vp.page.locator("#view").bounding_box()
    vp.page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    vp.page.mouse.wheel(0, -100)
    window = vp.eval("SW.state.window")
    assert window[2] - window[0] < 1.0
    zoomed = vp.frame(1.0)
    assert not np.array_equal(zoomed, full)
    ref = _offline(scene, TEST_PARAMS, 1.0, window=tuple(window))
    d = np.abs(zoomed.astype(int) - ref.astype(int))
    assert d.mean() <= PRECOMPUTED_TOL[0] and (d.max(-1) > 8).mean() <= PRECOMPUTED_TOL[1]


PHOTO = Path(__file__).resolve().parents[2] / ".." / "shared" / "photos" / "sklearn-china.jpg"


@pytest.mark.skipif(not PHOTO.exists(), reason=f"development photo {PHOTO} is not on this machine")
def test_real_photo_scene_from_its_folder(tmp_path, open_page):
    """A real JPEG scene folder (hand-made mask: the lower quarter; reflection: the photo
    mirrored about that line): the JPEG travels as itself and is decoded like PIL decodes it."""
    from PIL import Image

    from stillwave.scene import create_scene
    from stillwave.viewer.build import build_viewer_from_scene

    photo = np.asarray(Image.open(PHOTO).convert("RGB"))
    h, w = photo.shape[:2]
    shore = int(0.75 * h)
    mask = np.zeros((h, w), np.uint8)
    mask[shore:] = 255
    refl = photo.copy()
    refl[shore:] = photo[2 * shore - np.arange(shore, h) - 1]
    Image.fromarray(mask).save(tmp_path / "m.png")
    Image.fromarray(refl).save(tmp_path / "r.png")
    scene = create_scene(PHOTO, tmp_path / "scene", mask_path=tmp_path / "m.png", reflection_path=tmp_path / "r.png")
    html = build_viewer_from_scene(scene.root, ViewerSettings(grid=32))
    assert "data:image/jpeg;base64," in html
    p = tmp_path / "viewer.html"
    p.write_text(html)
    vp = open_page(p, f"w={w // 4}&paused=1")
    a, b = vp.frame(0.0), vp.frame(3.0)
    assert vp.errors == [] and vp.requests == [vp.url]
    rows = (np.arange(a.shape[0]) + 0.5) / a.shape[0]
    water_rows = rows * h >= shore + 4
    land_rows = rows * h < shore - 4
    assert np.abs(a[water_rows].astype(int) - b[water_rows]).mean() > 1.0
    assert np.array_equal(a[land_rows], b[land_rows])


def test_exported_json_renders_offline_like_the_page(scene, tmp_path, open_page):
    """End to end: `stillwave view` page -> slider edit -> export JSON -> `stillwave render
    --params` still; the offline still equals the page's frame within the full-march tolerance."""
    from PIL import Image

    from stillwave.cli import main
    from stillwave.params import dump_params_file
    from stillwave.scene import create_scene

    ph, m, rf = scene
    for name, a in (("p.png", ph), ("m.png", m), ("r.png", rf)):
        Image.fromarray(a).save(tmp_path / name)
    dump_params_file(str(tmp_path / "fit.json"), TEST_PARAMS)
    create_scene(tmp_path / "p.png", tmp_path / "s", mask_path=tmp_path / "m.png", reflection_path=tmp_path / "r.png",
                 params_path=tmp_path / "fit.json")
    assert main(["view", str(tmp_path / "s"), "-o", str(tmp_path / "v.html"), "--grid", str(GRID), "--mode", "full"]) == 0
    vp = open_page(tmp_path / "v.html")
    vp.eval("""() => { const e = document.getElementById('p-windspeed'); e.value = '9.5'; e.dispatchEvent(new Event('input'));
                       const f = document.getElementById('p-sh1y_g'); f.value = '0.6'; f.dispatchEvent(new Event('input')); }""")
    got = vp.frame(T)
    with vp.page.expect_download() as dl:
        vp.page.click("#export")
    exported = tmp_path / "edited.json"
    dl.value.save_as(exported)
    still = tmp_path / "still.png"
    assert main(["render", str(tmp_path / "s"), "-o", str(still), "--params", str(exported), "--time", str(T),
                 "--size", f"{W}x{H}", "--grid", str(GRID), "--quiet"]) == 0
    ref = np.asarray(Image.open(still).convert("RGB"))
    mean, frac, land = _stats(got, ref, m >= 128)
    assert mean <= FULL_TOL[0] and frac <= FULL_TOL[1] and land == 0
