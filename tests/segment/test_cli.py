"""`stillwave segment`: scene folder output, --mask, existing scenes, the no-water message."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from stillwave.cli import main


def _photo(tmp_path, h=240, w=320):
    rng = np.random.default_rng(0)
    img = np.zeros((h, w, 3), np.uint8)
    img[: h // 2] = (180, 200, 230)
    img[h // 2 :] = (20, 60, 120)
    img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    f = tmp_path / "lake.png"
    Image.fromarray(img).save(f)
    m = np.zeros((h, w), np.uint8)
    m[h // 2 :] = 255
    mf = tmp_path / "mask_in.png"
    Image.fromarray(m).save(mf)
    return f, mf, m


def test_user_mask_makes_a_scene(tmp_path):
    f, mf, m = _photo(tmp_path)
    out = tmp_path / "scene"
    assert main(["segment", str(f), "-o", str(out), "--mask", str(mf), "--quiet"]) == 0
    meta = json.loads((out / "scene.json").read_text())
    assert meta["files"]["mask"] == "mask.png"
    assert np.array_equal(np.asarray(Image.open(out / "mask.png")), m)
    assert (out / "mask_sheet.jpg").is_file()
    assert meta["provenance"]["mask"]["source"].startswith("file:")


def test_existing_scene_and_no_water_message(tmp_path, monkeypatch, capsys):
    f, mf, m = _photo(tmp_path)
    out = tmp_path / "scene"
    _make(f, out)
    import stillwave.segment.build as build
    import stillwave.segment.infer as infer

    monkeypatch.setattr(build, "build_water", lambda weights=None: build.build_random_water(0))
    monkeypatch.setattr(infer, "NetPredictor", lambda net, **kw: (lambda b: np.zeros(b.shape[:3], np.float32)))
    rc = main(["segment", str(out)])
    err = capsys.readouterr().err
    assert rc == 3
    assert "no water" in err and "--mask" in err and "0.00%" in err
    assert not (out / "mask.png").exists()  # nothing a later stage could trust
    assert (out / "mask_sheet.jpg").is_file()
    # The user's own mask on the existing scene.
    assert main(["segment", str(out), "--mask", str(mf), "--quiet"]) == 0
    assert np.array_equal(np.asarray(Image.open(out / "mask.png")), m)


def test_network_path_writes_mask(tmp_path, monkeypatch):
    f, mf, m = _photo(tmp_path)
    import stillwave.segment.build as build
    import stillwave.segment.infer as infer

    monkeypatch.setattr(build, "build_water", lambda weights=None: build.build_random_water(0))
    monkeypatch.setattr(infer, "NetPredictor",
                        lambda net, **kw: (lambda b: (b[..., 2] < 160).astype(np.float32)))
    out = tmp_path / "s"
    assert main(["segment", str(f), "-o", str(out), "--quiet"]) == 0
    got = np.asarray(Image.open(out / "mask.png"))
    assert got.shape == m.shape
    assert ((got >= 128) == (m >= 128)).mean() > 0.98
    meta = json.loads((out / "scene.json").read_text())
    assert meta["provenance"]["segment"]["levels"]


def test_errors_are_one_line(tmp_path, capsys):
    assert main(["segment", str(tmp_path / "missing.jpg"), "-o", str(tmp_path / "o")]) == 2
    assert "not found" in capsys.readouterr().err
    f, mf, m = _photo(tmp_path)
    assert main(["segment", str(f)]) == 2
    assert "-o DIR" in capsys.readouterr().err
    bad = tmp_path / "small.png"
    Image.fromarray(np.zeros((10, 20), np.uint8) + 255).save(bad)
    assert main(["segment", str(f), "-o", str(tmp_path / "o2"), "--mask", str(bad)]) == 2


def _make(f, out):
    from stillwave.scene import create_scene

    create_scene(f, out)
    return True


@pytest.mark.slow
def test_shipped_model_on_a_real_photo(tmp_path, photo_paths):
    from stillwave.segment.build import WATER_WEIGHTS

    if not WATER_WEIGHTS.is_file():
        pytest.skip("no shipped weights yet")
    kodak = [p for p in photo_paths if p.name == "kodak-kodim06.png"]
    if not kodak:
        pytest.skip("kodim06 is not among the development photos")
    out = tmp_path / "k"
    assert main(["segment", str(kodak[0]), "-o", str(out), "--quiet"]) == 0
    mask = np.asarray(Image.open(out / "mask.png"))
    assert mask.shape == (512, 768)
    assert (mask[300:] >= 128).mean() > 0.5 and (mask[:100] >= 128).mean() < 0.1  # sea below, sky above
