"""How each look gets its reflection texture (TimelapseSettings.textures): 'map' moves look 0's
texture by the look's own colour map (one network run), 'network' runs the network per look."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image


def _inputs(tmp_path, make_synthetic_scene):
    photo, mask, _ = make_synthetic_scene(96, 64)
    pp, mp = tmp_path / "photo.png", tmp_path / "mask.png"
    Image.fromarray(photo).save(pp)
    Image.fromarray(mask).save(mp)
    ref = np.zeros((20, 30, 3), np.uint8)
    ref[:10] = (240, 140, 50)
    ref[10:] = (60, 30, 80)
    rp = tmp_path / "sunset.png"
    Image.fromarray(ref).save(rp)
    return pp, mp, rp


def _count_reflect(monkeypatch):
    import stillwave.reflect as reflect

    real = reflect.reflect_scene
    calls = []

    def counted(scene, *a, **k):
        calls.append(str(getattr(scene, "root", scene)))
        return real(scene, *a, **k)

    monkeypatch.setattr(reflect, "reflect_scene", counted)
    return calls


def test_network_textures_run_the_network_per_look(tmp_path, make_synthetic_scene, monkeypatch):
    """--textures network: the network on each look's recoloured photo (the paper's way); the
    default 'map' is checked in test_timelapse_end_to_end (one run, look 0's texture mapped)."""
    from stillwave.scene import Scene
    from stillwave.timelapse import TimelapseSettings, preset_map, timelapse

    pp, mp, _ = _inputs(tmp_path, make_synthetic_scene)
    calls = _count_reflect(monkeypatch)
    out = tmp_path / "tl"
    timelapse(pp, out, TimelapseSettings(presets=("night",), mask=mp, max_evals=2, budget_seconds=60, seed=5,
                                         video=False, viewer=False, reflect_work_size=224, textures="network"))
    scene = Scene.open(out)
    tex0, photo = scene.reflection(), scene.photo()
    assert len(calls) == 2  # once per look
    assert np.array_equal(scene.look_photo(1), preset_map(photo, "night")(photo))
    assert not np.array_equal(scene.look_reflection(1), preset_map(photo, "night")(tex0))
    assert scene.look_reflection(1).mean() < tex0.mean() - 20  # the night look's texture is darker


def test_unknown_texture_mode_is_refused(tmp_path, make_synthetic_scene):
    from stillwave.errors import InputError
    from stillwave.timelapse import TimelapseSettings, timelapse

    pp, mp, _ = _inputs(tmp_path, make_synthetic_scene)
    with pytest.raises(InputError, match="--textures"):
        timelapse(pp, tmp_path / "tl", TimelapseSettings(presets=("dusk",), mask=mp, textures="copy"))
    assert not (tmp_path / "tl").exists()
