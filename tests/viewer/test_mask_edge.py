"""The viewer's mask-edge overlay: an outline of the water mask over the frame, so a
user sees what to fix with `stillwave segment --water / --land`. Headless chromium, as the other
browser tests; the expected edge is computed here in numpy from the mask, independently of the page."""

from __future__ import annotations

import base64

import numpy as np
import pytest

from stillwave.viewer.build import ViewerSettings, build_viewer_html

from .scenes import TEST_PARAMS, synthetic_scene

pytestmark = pytest.mark.browser

W, H = 192, 108


def _expected_edge(mask: np.ndarray, out_w: int, out_h: int, win=(0.0, 0.0, 1.0, 1.0)) -> np.ndarray:
    """Canvas pixels on the water (nearest photo pixel) with a 4-neighbour off it."""
    h, w = mask.shape
    x0, y0, x1, y1 = win
    cols = np.clip(np.floor((x0 + (np.arange(out_w) + 0.5) / out_w * (x1 - x0)) * w).astype(int), 0, w - 1)
    rows = np.clip(np.floor((y0 + (np.arange(out_h) + 0.5) / out_h * (y1 - y0)) * h).astype(int), 0, h - 1)
    wet = mask[rows][:, cols] >= 128
    dry = np.pad(~wet, 1, constant_values=False)  # the border is no edge
    near_dry = dry[:-2, 1:-1] | dry[2:, 1:-1] | dry[1:-1, :-2] | dry[1:-1, 2:]
    return (wet & near_dry).astype(np.uint8)


@pytest.fixture(scope="module")
def two_ponds(tmp_path_factory):
    """The synthetic scene with a second, separate water body (a pond in the sky's corner) and an island."""
    ph, m, rf = synthetic_scene(W, H)
    m = m.copy()
    m[10:25, 10:40] = 255   # a pond far from the lake
    m[80:86, 60:90] = 0     # an island in the lake
    p = tmp_path_factory.mktemp("edge") / "v.html"
    p.write_text(build_viewer_html(ph, m, rf, TEST_PARAMS, ViewerSettings(grid=16)))
    return p, m


def _edge(vp) -> np.ndarray:
    return np.frombuffer(base64.b64decode(vp.eval("SW.maskEdgePixels()")), np.uint8).reshape(vp.info["height"], vp.info["width"])


def test_edge_is_off_by_default_and_outlines_every_water_body(two_ponds, open_page):
    path, m = two_ponds
    vp = open_page(path)
    assert vp.eval("document.getElementById('edge').style.display") == "none"
    frame_before = vp.frame(0.5)
    vp.page.click("#mask-edge")  # the panel's toggle
    assert vp.eval("SW.state.maskEdge") is True
    assert vp.eval("document.getElementById('edge').style.display") == "block"
    got = _edge(vp)
    want = _expected_edge(m, vp.info["width"], vp.info["height"])
    assert want.sum() > 100
    assert np.array_equal(got, want)
    # both water bodies and the island's shore are outlined
    assert got[10:25, 10:40].sum() > 0 and got[80:86, 60:90].sum() == 0 and got[79:87, 59:91].sum() > 0
    # the frame itself (screenshots, readPixels) is the same with the overlay on
    assert np.array_equal(vp.frame(0.5), frame_before)
    # the overlay sits exactly on the frame and lets the mouse through to it
    a = vp.page.locator("#view").bounding_box()
    b = vp.page.locator("#edge").bounding_box()
    assert all(abs(a[k] - b[k]) < 0.5 for k in ("x", "y", "width", "height"))
    assert vp.eval("getComputedStyle(document.getElementById('edge')).pointerEvents") == "none"
    vp.page.click("#mask-edge")
    assert vp.eval("document.getElementById('edge').style.display") == "none"
    assert vp.errors == []


def test_edge_follows_zoom_and_url(two_ponds, open_page):
    path, m = two_ponds
    vp = open_page(path, "w=192&paused=1&edge=1")
    assert vp.eval("SW.state.maskEdge") is True and vp.eval("document.getElementById('mask-edge').checked") is True
    win = [0.25, 0.4, 0.75, 0.9]
    vp.eval(f"SW.setWindow({win})")
    vp.frame(0.5)  # a frame: the animation loop redraws the overlay for the new window
    vp.page.wait_for_function("() => true")
    vp.page.wait_for_timeout(100)
    got = _edge(vp)
    win = vp.eval("SW.state.window")
    want = _expected_edge(m, vp.info["width"], vp.info["height"], tuple(win))
    assert np.array_equal(got, want)
    assert not np.array_equal(got, _expected_edge(m, vp.info["width"], vp.info["height"]))
    assert vp.errors == []


def test_photo_pixel_under_the_mouse(two_ponds, open_page):
    path, m = two_ponds
    vp = open_page(path)
    box = vp.page.locator("#view").bounding_box()
    vp.page.mouse.move(box["x"] + 0.25 * box["width"], box["y"] + 0.75 * box["height"])
    txt = vp.eval("document.getElementById('photo-xy').textContent")
    x, y = (int(v) for v in txt.split()[-1].split(","))
    assert abs(x - 0.25 * W) <= 1 and abs(y - 0.75 * H) <= 1
    assert vp.eval("SW.photoPixel(0.5, 0.5)") == [W // 2, H // 2]
