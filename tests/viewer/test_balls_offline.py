"""The viewer's beach balls against the offline renderer's (render.balls): the same model.

A frame with two balls (one near the camera, one farther; both reflected and seen through the
water) in the full-march mode at t = 1.3 s against render_frame(balls=...), over the water and the
balls: the mean |viewer - offline| within the full-march tolerance of test_browser, and at most
1.5% of the pixels beyond 8 levels (a ball's silhouette and its gore edges are hard edges: float32
on the GPU against float64 moves a few of them by a pixel). Balls stored in scene.json come up
in `stillwave view`'s page, and its JSON export holds them.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from stillwave.render.balls import Ball
from stillwave.viewer.build import ViewerSettings, build_viewer_html

from .scenes import TEST_PARAMS, synthetic_scene

pytestmark = pytest.mark.browser

W, H, GRID, T = 192, 108, 128, 1.3
BALLS = (Ball(0.5, 0.8, 1.0, "#ffff00"), Ball(0.3, 0.65, 0.8, "#2050ff"))


@pytest.fixture(scope="module")
def scene():
    return synthetic_scene(W, H)


def _offline(scene, balls):
    from stillwave.render import RenderSettings, SceneImages, render_frame

    ph, m, rf = scene
    return render_frame(SceneImages.from_arrays(ph, m, rf), TEST_PARAMS, T, size=(W, H),
                        settings=RenderSettings(grid=GRID), balls=balls)


def test_balls_match_the_offline_renderer(scene, tmp_path, open_page):
    ph, m, rf = scene
    p = tmp_path / "viewer.html"
    p.write_text(build_viewer_html(ph, m, rf, TEST_PARAMS, ViewerSettings(grid=GRID, mode="full"), balls=BALLS))
    vp = open_page(p, "w=192&paused=1&mode=full")
    assert vp.eval("SW.state.balls.length") == len(BALLS)
    got = vp.frame(T)
    ref = _offline(scene, BALLS)
    plain = _offline(scene, ())
    balls_px = np.abs(ref.astype(int) - plain).max(-1) > 12
    assert balls_px.sum() > 100  # the balls, their reflections and what is seen through the water
    d = np.abs(got.astype(int) - ref.astype(int))
    area = (m >= 128) | balls_px
    mean, frac = float(d[area].mean()), float((d.max(-1) > 8)[area].mean())
    on_balls = float(d[balls_px].mean())
    print(f"balls: mean |diff| {mean:.3f} levels, {100 * frac:.2f}% > 8 levels; on the balls' pixels {on_balls:.2f}")
    assert mean <= 0.25 and frac <= 0.015
    assert on_balls <= 3.0
    assert vp.errors == []


def test_scene_balls_come_up_in_view_and_export(scene, tmp_path, open_page):
    from PIL import Image

    from stillwave.cli import main
    from stillwave.params import dump_params_file
    from stillwave.scene import Scene, create_scene

    ph, m, rf = scene
    for name, a in (("p.png", ph), ("m.png", m), ("r.png", rf)):
        Image.fromarray(a).save(tmp_path / name)
    dump_params_file(str(tmp_path / "fit.json"), TEST_PARAMS)
    s = create_scene(tmp_path / "p.png", tmp_path / "s", mask_path=tmp_path / "m.png", reflection_path=tmp_path / "r.png",
                     params_path=tmp_path / "fit.json")
    s.set_balls(BALLS)
    assert main(["view", str(tmp_path / "s"), "-o", str(tmp_path / "v.html"), "--grid", str(GRID), "--mode", "full"]) == 0
    vp = open_page(tmp_path / "v.html")
    assert vp.eval("SW.state.balls.map((b) => [b.u, b.v, b.radius, b.color])") == [
        [b.u, b.v, b.radius, b.color] for b in BALLS]
    with vp.page.expect_download() as dl:
        vp.page.click("#export")
    out = tmp_path / "edited.json"
    dl.value.save_as(out)
    obj = json.loads(out.read_text())
    assert [Ball.from_json(b) for b in obj["balls"]] == list(Scene.open(tmp_path / "s").balls())
    assert vp.errors == []
