"""Beach balls on the water (paper §6, Fig. 9a; render.balls): seen directly, reflected, carried by
the waves, in the loop; the --ball option and scene.json."""

from __future__ import annotations

import json
from dataclasses import replace
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from stillwave.errors import InputError
from stillwave.params import Params
from stillwave.render import RenderSettings, SceneImages, render_frame
from stillwave.render.balls import Ball, check_balls_on_water, parse_ball
from stillwave.render.camera import Camera
from stillwave.scene import Scene, create_scene

W, H = 192, 128
P = Params(windspeed=5.0, winddir=60.0, choppiness=1.0, height=3.0, angle=80.0, fov=50.0, patch_size=256.0)
CALM = RenderSettings(grid=64, amplitude=0.0)
ROUGH = RenderSettings(grid=64)
YELLOW = "#ffff00"


@pytest.fixture(scope="module")
def images(make_synthetic_scene):
    ph, m, rf = make_synthetic_scene(W, H, shore=0.45)
    return SceneImages.from_arrays(ph, m, rf)


def _changed(a, b, thr=12):
    return np.abs(a.astype(int) - b.astype(int)).max(-1) > thr


def _pix(cam, x, y, z):
    uv = cam.project(np.array([[x, y, z]]))[0]
    return int(uv[1] * H), int(uv[0] * W)


def test_parse_ball_and_json():
    b = parse_ball("0.5,0.8,0.6,yellow")
    assert (b.u, b.v, b.radius, b.color) == (0.5, 0.8, 0.6, "#ffff00")
    assert parse_ball("0.2,0.9") == Ball(0.2, 0.9)
    assert Ball.from_json(b.to_json()) == b
    for bad in ("0.5", "a,b", "0.5,1.5", "0.5,0.5,-1", "0.5,0.5,1,notacolour"):
        with pytest.raises(InputError):
            parse_ball(bad)


def test_reflection_below_on_calm_water_breaks_up_on_rough(images):
    ball = Ball(0.5, 0.75, 0.5, YELLOW)
    cam = Camera.from_params(P, images.aspect)
    from stillwave.render.balls import ball_anchors

    ax, az = ball_anchors([ball], cam)[0]
    calm0 = render_frame(images, P, 1.0, settings=CALM)
    calm = render_frame(images, P, 1.0, settings=CALM, balls=[ball])
    ch = _changed(calm, calm0)
    # on a flat mirror the ball's centre floats 0.5 r above the water, its image 0.5 r below
    top = _pix(cam, ax, 1.2 * ball.radius, az)     # the ball itself
    mirror = _pix(cam, ax, -1.2 * ball.radius, az)  # its reflection
    assert mirror[0] > top[0] + 2
    assert ch[top] and ch[mirror]
    # the reflection is below the ball and about under it
    ys, xs = np.nonzero(ch)
    below = ys > _pix(cam, ax, 0.0, az)[0] + 1
    # both show yellow gores (the reflection darker: Fresnel)
    yellow = calm.astype(int) @ np.array([1, 1, -2])
    assert yellow[ys[~below], xs[~below]].max() > 150
    assert yellow[ys[below], xs[below]].max() > 20
    assert below.sum() > 10 and abs(xs[below].mean() - top[1]) < 3
    # rough water: the image is broken up, not the calm one's compact patch
    pr = replace(P, windspeed=9.0, choppiness=1.5)
    rough0 = render_frame(images, pr, 1.0, settings=ROUGH)
    rough = render_frame(images, pr, 1.0, settings=ROUGH, balls=[ball])
    rch = _changed(rough, rough0)
    calm_reflection = ch & (np.arange(H)[:, None] > _pix(cam, ax, -0.2 * ball.radius, az)[0])
    rough_reflection = rch & (np.arange(H)[:, None] > _pix(cam, ax, -0.2 * ball.radius, az)[0])
    overlap = (calm_reflection & rough_reflection).sum() / calm_reflection.sum()
    print(f"calm reflection {calm_reflection.sum()} px, rough {rough_reflection.sum()} px, overlap {overlap:.2f}")
    assert overlap < 0.7
    assert not np.array_equal(calm_reflection, rough_reflection)


def test_far_ball_is_smaller(images):
    base = render_frame(images, P, 1.0, settings=CALM)
    sizes = []
    for v in (0.9, 0.55):
        b = Ball(0.5, v, 0.5, YELLOW)
        sizes.append(_changed(render_frame(images, P, 1.0, settings=CALM, balls=[b]), base).sum())
    print("near, far ball pixels:", sizes)
    assert sizes[0] > 2 * sizes[1] > 0


def test_balls_bob_and_the_loop_stays_exact(images):
    from stillwave.render.frames import _prepare
    from stillwave.render.layout import BALL_X, BALL_Y, BALL_Z

    st = RenderSettings(grid=64, loop_seconds=4.0)
    balls = [Ball(0.5, 0.75, 0.5, YELLOW), Ball(0.3, 0.85, 0.3, "#00ff00")]
    states = [_prepare([P], t, images, st, balls)[0].balls[0] for t in (0.0, 1.0, 2.0, 3.0)]
    # heights differ at t and t + T/4; the centre moves horizontally too, and stays put on average
    assert np.abs(states[0][:, BALL_Y] - states[1][:, BALL_Y]).min() > 1e-3
    assert np.abs(states[0][:, BALL_X] - states[1][:, BALL_X]).min() > 1e-4
    assert np.abs(states[0][:, BALL_Z] - states[2][:, BALL_Z]).min() > 1e-4
    a = render_frame(images, P, 0.0, size=(W, H), settings=st, balls=balls)
    b = render_frame(images, P, 4.0, size=(W, H), settings=st, balls=balls)
    assert np.array_equal(a, b)
    c = render_frame(images, P, 1.0, size=(W, H), settings=st, balls=balls)
    assert not np.array_equal(a, c)


def test_ball_off_the_water(images):
    with pytest.raises(InputError, match="not on the water"):
        render_frame(images, P, 0.0, settings=CALM, balls=[Ball(0.5, 0.1)])
    with pytest.raises(InputError, match="horizon"):
        check_balls_on_water([Ball(0.5, 0.02)], np.full((H, W), 255, np.uint8),
                             Camera.from_params(Params(angle=60.0, fov=80.0), W / H))


def test_cli_ball_option_and_scene_json(tmp_path, make_synthetic_scene):
    ph, m, rf = make_synthetic_scene(160, 96, shore=0.5)
    for name, a in (("p.png", ph), ("m.png", m), ("r.png", rf)):
        Image.fromarray(a).save(tmp_path / name)
    d = tmp_path / "scene"
    create_scene(tmp_path / "p.png", d, mask_path=tmp_path / "m.png", reflection_path=tmp_path / "r.png")
    cmd = [sys.executable, "-m", "stillwave", "render", str(d), "--quiet", "--grid", "64", "--set", "height=3",
           "--set", "angle=80"]
    plain = tmp_path / "plain.png"
    r = subprocess.run(cmd + ["-o", str(plain)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    before = (d / "scene.json").read_bytes()
    # a ball on land: a clear error, nothing stored
    r = subprocess.run(cmd + ["-o", str(tmp_path / "x.png"), "--ball", "0.5,0.2"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 2 and "not on the water" in r.stderr and "Traceback" not in r.stderr
    assert (d / "scene.json").read_bytes() == before
    # a ball on the water but another option refused (checked after the balls): still nothing stored
    for bad in (["--size", "foo"], ["--grid", "100"]):
        r = subprocess.run(cmd[:-4] + ["-o", str(tmp_path / "x.png"), "--ball", "0.5,0.8", "--set", "height=3",
                                       "--set", "angle=80"] + bad, capture_output=True, text=True, timeout=600)
        assert r.returncode == 2 and "Traceback" not in r.stderr, (bad, r.stderr)
        assert (d / "scene.json").read_bytes() == before, bad
    with_ball = tmp_path / "ball.png"
    r = subprocess.run(cmd + ["-o", str(with_ball), "--ball", "0.5,0.8,0.5,yellow", "--ball", "0.3,0.7"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    meta = json.loads((d / "scene.json").read_text())
    assert meta["balls"] == [{"u": 0.5, "v": 0.8, "radius": 0.5, "color": "#ffff00"},
                             {"u": 0.3, "v": 0.7, "radius": 0.5, "color": "#e8312a"}]
    assert Scene.open(d).balls() == [Ball(0.5, 0.8, 0.5, "#ffff00"), Ball(0.3, 0.7)]
    a, b = np.asarray(Image.open(plain)), np.asarray(Image.open(with_ball))
    assert _changed(a, b).sum() > 20
    # the stored balls are drawn again without --ball; --no-balls removes them
    again = tmp_path / "again.png"
    subprocess.run(cmd + ["-o", str(again)], check=True, timeout=600)
    assert np.array_equal(np.asarray(Image.open(again)), b)
    subprocess.run(cmd + ["-o", str(again), "--no-balls"], check=True, timeout=600)
    assert np.array_equal(np.asarray(Image.open(again)), a)
    assert "balls" not in json.loads((d / "scene.json").read_text())
