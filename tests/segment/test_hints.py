"""A person's hints on the water mask: clicks and scribbles (stillwave.segment.hints, `stillwave
segment DIR --water X,Y --land X,Y --scribble PNG`), and what bad hints do (nothing)."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from PIL import Image

from stillwave.cli import main
from stillwave.errors import InputError
from stillwave.segment.hints import Hints, load_scribble, parse_point, refine_mask


def _lake(h=240, w=320, seed=0):
    """Sky over a lake; the lake's right third is a darker bay (a dark stream under trees)
    and a grey jetty (land) sticks into the lake from the left."""
    rng = np.random.default_rng(seed)
    img = np.zeros((h, w, 3), np.float32)
    img[: h // 2] = (185, 205, 230)
    img[h // 2 :] = (40, 80, 130)
    img[h // 2 :, 2 * w // 3 :] = (25, 45, 70)
    img[h // 2 + 40 : h // 2 + 60, : w // 3] = (150, 140, 120)
    img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    truth = np.zeros((h, w), np.uint8)
    truth[h // 2 :] = 255
    truth[h // 2 + 40 : h // 2 + 60, : w // 3] = 0
    return img, truth


def _net_mask(truth):
    """What a network might say: the dark bay missed, the jetty taken for water."""
    h, w = truth.shape
    m = truth.copy()
    m[h // 2 :, 2 * w // 3 :] = 0
    m[h // 2 + 40 : h // 2 + 60, : w // 3] = 255
    return m


def test_parse_point():
    assert parse_point("12,34") == (12, 34)
    assert parse_point(" 12.4 , 33.6 ") == (12, 34)
    for bad in ("12", "a,b", "1,2,3", "nan,1", ""):
        with pytest.raises(InputError):
            parse_point(bad)


def test_a_water_click_takes_the_missed_bay_and_leaves_the_rest():
    img, truth = _lake()
    m = _net_mask(truth)
    out = refine_mask(img, m, Hints(water=((290, 200),)))
    h, w = truth.shape
    bay = np.s_[h // 2 + 3 :, 2 * w // 3 + 3 :]
    assert (out[bay] >= 128).mean() > 0.97
    # The sky and the left part of the lake, far from the bay, are what they were (to the byte).
    far = np.s_[: h // 2 - 20, : w // 2]
    assert np.array_equal(out[far], m[far])
    assert np.array_equal(out[h // 2 + 70 :, : w // 3], m[h // 2 + 70 :, : w // 3])


def test_a_land_click_removes_the_jetty():
    img, truth = _lake()
    m = _net_mask(truth)
    out = refine_mask(img, m, Hints(land=((40, 170),)))
    h, w = truth.shape
    jetty = np.s_[h // 2 + 43 : h // 2 + 57, 3 : w // 3 - 3]
    assert (out[jetty] < 128).mean() > 0.97
    # the water around it stays water
    assert (out[h // 2 + 5 : h // 2 + 30, : w // 3] >= 128).mean() > 0.97
    assert (out[h // 2 + 70 :, : w // 3] >= 128).mean() > 0.97


def test_both_clicks_together_and_a_scribble_agree(tmp_path):
    img, truth = _lake()
    m = _net_mask(truth)
    clicks = refine_mask(img, m, Hints(water=((290, 200),), land=((40, 170),)))
    iou = lambda a: ((a >= 128) & (truth >= 128)).sum() / ((a >= 128) | (truth >= 128)).sum()
    assert iou(m) < 0.8 and iou(clicks) > 0.97
    # the same hints painted: blue = water, red = land, the rest transparent
    s = np.zeros(img.shape[:2] + (4,), np.uint8)
    s[195:205, 285:295] = (0, 0, 255, 255)
    s[165:175, 35:45] = (255, 0, 0, 255)
    f = tmp_path / "scribble.png"
    Image.fromarray(s).save(f)
    assert iou(refine_mask(img, m, Hints(scribble=f))) > 0.97


def test_scribble_rules(tmp_path):
    g = np.full((20, 30), 128, np.uint8)
    g[2, 3], g[5, 6] = 255, 0
    f = tmp_path / "grey.png"
    Image.fromarray(g).save(f)
    water, land = load_scribble(f, (30, 20))
    assert water.sum() == 1 and water[2, 3] and land.sum() == 1 and land[5, 6]
    with pytest.raises(InputError, match="30x20 pixels but the photo is 40x20"):
        load_scribble(f, (40, 20))
    Image.fromarray(np.full((20, 30), 128, np.uint8)).save(f)
    with pytest.raises(InputError, match="no hint"):
        load_scribble(f, (30, 20))
    (tmp_path / "junk.png").write_bytes(b"not an image")
    with pytest.raises(InputError, match="not an image"):
        load_scribble(tmp_path / "junk.png", (30, 20))


def test_hints_outside_the_photo_are_refused():
    img, truth = _lake()
    for h in (Hints(water=((320, 10),)), Hints(land=((-1, 10),)), Hints(water=((10, 240),))):
        with pytest.raises(InputError, match="outside the photo"):
            refine_mask(img, truth, h)
    Hints(water=((319, 239),)).validate((320, 240))


# --- the command ----------------------------------------------------------------------------
def _scene(tmp_path):
    img, truth = _lake()
    f = tmp_path / "lake.png"
    Image.fromarray(img).save(f)
    mf = tmp_path / "net_mask.png"
    Image.fromarray(_net_mask(truth)).save(mf)
    out = tmp_path / "scene"
    assert main(["segment", str(f), "-o", str(out), "--mask", str(mf), "--quiet"]) == 0
    return f, out, truth


def _digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def test_cli_clicks_refine_the_scene_mask(tmp_path):
    f, out, truth = _scene(tmp_path)
    assert main(["segment", str(out), "--water", "290,200", "--land", "40,170", "--quiet"]) == 0
    got = np.asarray(Image.open(out / "mask.png"))
    assert (((got >= 128) == (truth >= 128)).mean()) > 0.98
    meta = json.loads((out / "scene.json").read_text())
    rec = meta["provenance"]["segment"]
    assert rec["hints"]["water"] == [[290, 200]] and rec["hints"]["land"] == [[40, 170]]


@pytest.mark.parametrize("args, message", [
    (["--water", "320,10"], "outside the photo"),
    (["--land", "5,-3"], "outside the photo"),
    (["--water", "12"], "X,Y"),
    (["--scribble", "MISSING"], "scribble not found"),
    (["--scribble", "SMALL"], "draw it on the photo itself"),
])
def test_cli_bad_hints_change_nothing(tmp_path, capsys, args, message):
    f, out, truth = _scene(tmp_path)
    small = tmp_path / "small.png"
    blue = np.zeros((24, 32, 3), np.uint8)
    blue[..., 2] = 255
    Image.fromarray(blue).save(small)
    args = [str(tmp_path / "missing.png") if a == "MISSING" else str(small) if a == "SMALL" else a for a in args]
    before = _digest(out)
    capsys.readouterr()
    assert main(["segment", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert _digest(out) == before


def test_cli_hints_need_a_scene_folder(tmp_path, capsys):
    img, truth = _lake()
    f = tmp_path / "lake.png"
    Image.fromarray(img).save(f)
    assert main(["segment", str(f), "--water", "10,200"]) == 2
    assert "-o DIR" in capsys.readouterr().err
    # a hint outside the photo is refused before a new scene folder is made
    assert main(["segment", str(f), "-o", str(tmp_path / "new"), "--water", "999,200"]) == 2
    assert "outside the photo" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()
    assert main(["segment", str(tmp_path / "no_such_scene"), "--water", "10,200"]) == 2


def test_api_hints_in_settings(tmp_path):
    from stillwave.segment import SegmentSettings, segment_scene

    f, out, truth = _scene(tmp_path)
    before = _digest(out)
    with pytest.raises(InputError, match="outside the photo"):
        segment_scene(out, SegmentSettings(water=((1000, 10),)))
    assert _digest(out) == before
    res = segment_scene(out, SegmentSettings(water=((290, 200),), land=((40, 170),)))
    got = np.asarray(Image.open(res.mask))
    assert (((got >= 128) == (truth >= 128)).mean()) > 0.98
    assert res.source.startswith("hints")


def test_separate_water_bodies_keep_their_own_components(tmp_path, monkeypatch):
    """A pond and a lake: the mask keeps both (nothing keeps only the largest component)."""
    import cv2

    import stillwave.segment.build as build
    import stillwave.segment.infer as infer

    h, w = 240, 320
    img = np.full((h, w, 3), (120, 150, 90), np.uint8)  # grass
    img[: h // 3] = (185, 205, 230)  # sky
    cv2.ellipse(img, (80, 170), (50, 25), 0, 0, 360, (40, 80, 130), -1)  # a pond
    cv2.rectangle(img, (180, 120), (319, 239), (35, 75, 125), -1)  # a lake
    f = tmp_path / "two.png"
    Image.fromarray(img).save(f)
    monkeypatch.setattr(build, "build_water", lambda weights=None: build.build_random_water(0))
    # a stand-in network: dark blue is water
    monkeypatch.setattr(infer, "NetPredictor",
                        lambda net, **kw: (lambda b: ((b[..., 0] < 60) & (b[..., 2] > 100)).astype(np.float32)))
    out = tmp_path / "s"
    assert main(["segment", str(f), "-o", str(out), "--quiet"]) == 0
    m = np.asarray(Image.open(out / "mask.png")) >= 128
    n, lab = cv2.connectedComponents(m.astype(np.uint8))
    assert n - 1 == 2
    assert m[170, 80] and m[200, 250] and not m[170, 150]
