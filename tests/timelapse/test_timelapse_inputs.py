"""stillwave timelapse: bad input is refused before anything is written, and the
colour transfer / cross-fade pieces."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from stillwave.errors import InputError


def _photo(tmp_path, make_synthetic_scene, w=96, h=64):
    photo, mask, _ = make_synthetic_scene(w, h)
    p = tmp_path / "photo.png"
    Image.fromarray(photo).save(p)
    m = tmp_path / "mask.png"
    Image.fromarray(mask).save(m)
    return p, m


def _run(photo, out, **kw):
    from stillwave.timelapse import TimelapseSettings, timelapse

    return timelapse(photo, out, TimelapseSettings(**kw))


def test_reference_not_an_image(tmp_path, make_synthetic_scene):
    photo, mask = _photo(tmp_path, make_synthetic_scene)
    bad = tmp_path / "notes.jpg"
    bad.write_text("not a picture")
    with pytest.raises(InputError, match="notes.jpg"):
        _run(photo, tmp_path / "out", refs=(bad,), mask=mask)
    assert not (tmp_path / "out").exists()
    with pytest.raises(InputError, match="not found"):
        _run(photo, tmp_path / "out", refs=(tmp_path / "missing.png",), mask=mask)
    assert not (tmp_path / "out").exists()


def test_unknown_preset_lists_the_presets(tmp_path, make_synthetic_scene):
    photo, mask = _photo(tmp_path, make_synthetic_scene)
    with pytest.raises(InputError, match=r"unknown preset 'noon'.*dawn.*golden-hour.*night"):
        _run(photo, tmp_path / "out", presets=("noon",), mask=mask)
    assert not (tmp_path / "out").exists()


def test_one_look_is_no_timelapse(tmp_path, make_synthetic_scene):
    photo, mask = _photo(tmp_path, make_synthetic_scene)
    with pytest.raises(InputError, match="no time-lapse"):
        _run(photo, tmp_path / "out", mask=mask)
    assert not (tmp_path / "out").exists()


def test_64_looks_are_bounded(tmp_path, make_synthetic_scene):
    from stillwave.timelapse import MAX_LOOKS

    photo, mask = _photo(tmp_path, make_synthetic_scene)
    with pytest.raises(InputError, match=rf"64 looks: a time-lapse has at most {MAX_LOOKS}"):
        _run(photo, tmp_path / "out", presets=("dusk",) * 63, mask=mask)
    assert not (tmp_path / "out").exists()


def test_cli_messages_and_exit_codes(tmp_path, make_synthetic_scene, capsys):
    from stillwave.cli import main

    photo, mask = _photo(tmp_path, make_synthetic_scene)
    assert main(["timelapse", str(photo), "-o", str(tmp_path / "o"), "--preset", "noon"]) == 2
    assert "unknown preset 'noon'" in capsys.readouterr().err
    assert main(["timelapse", str(photo), "-o", str(tmp_path / "o")]) == 2
    assert "no time-lapse" in capsys.readouterr().err
    assert main(["timelapse", str(photo), "-o", str(tmp_path / "o"), "--preset", "dusk", "--hold", "5"]) == 2
    assert "--hold" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_reference_of_another_size_is_only_a_colour_source():
    from stillwave.timelapse import recolor_like

    rng = np.random.default_rng(0)
    photo = (rng.random((60, 90, 3)) * 255).astype(np.uint8)
    ref = np.empty((37, 211, 3), np.uint8)
    ref[:] = (200, 120, 40)
    ref = np.clip(ref + rng.normal(0, 8, ref.shape), 0, 255).astype(np.uint8)
    out = recolor_like(photo, ref, seed=1)
    assert out.shape == photo.shape and out.dtype == np.uint8
    assert np.abs(out.reshape(-1, 3).mean(0) - ref.reshape(-1, 3).mean(0)).max() < 4
    np.testing.assert_array_equal(out, recolor_like(photo, ref, seed=1))  # seeded: the same bytes


def test_presets_reach_their_targets():
    import cv2

    from stillwave.timelapse import PRESETS, recolor_preset

    rng = np.random.default_rng(2)
    photo = (rng.random((64, 96, 3)) * 200 + 20).astype(np.uint8)
    for name, pr in PRESETS.items():
        out = recolor_preset(photo, name)
        lab = cv2.cvtColor(out.astype(np.float32) / 255, cv2.COLOR_RGB2LAB).reshape(-1, 3).mean(0)
        assert abs(lab[0] - pr.lightness) < 4, name
        assert abs(lab[2] - pr.b) < 6, name
    assert not np.array_equal(recolor_preset(photo, "dusk"), recolor_preset(photo, "night"))


def test_look_weights_hold_fade_and_loop():
    from stillwave.timelapse.video import look_weights

    assert look_weights(0.0, 3, 4.0, 1.0) == (0, 1, 0.0)
    assert look_weights(0.99, 3, 4.0, 1.0)[2] == 0.0  # the hold
    i, j, w = look_weights(2.5, 3, 4.0, 1.0)
    assert (i, j) == (0, 1) and w == pytest.approx(0.5)
    assert look_weights(4.0, 3, 4.0, 1.0) == (1, 2, 0.0)
    i, j, w = look_weights(11.999, 3, 4.0, 1.0)  # the last look fades into the first
    assert (i, j) == (2, 0) and w > 0.999
    assert look_weights(12.0, 3, 4.0, 1.0) == (0, 1, 0.0)


def test_median_geometry():
    from stillwave import Params
    from stillwave.timelapse import GEOMETRY_NAMES, median_geometry

    sets = [Params(windspeed=w, fov=f, oc_r=o) for w, f, o in ((3, 50, 0.1), (9, 70, 0.9), (4, 45, 0.5))]
    med = median_geometry(sets)
    assert med["windspeed"] == 4 and med["fov"] == 50
    assert set(med) == set(GEOMETRY_NAMES) and "oc_r" not in med
    # the wind direction is axial (0 and 180 degrees are the same sea): 2, 178 and 90 -> 2 or 178, not 90
    dirs = median_geometry([Params(winddir=a) for a in (2.0, 178.0, 90.0)])["winddir"]
    assert dirs in (2.0, 178.0)
    assert median_geometry([Params(winddir=a) for a in (10.0, 20.0, 30.0)])["winddir"] == 20.0
