"""`stillwave render DIR --index i` of a time-lapse scene shows look i: its set with its own photo and
reflection texture (a user asking for look i expects look i's colours, not look 0's photo)."""

from __future__ import annotations

import numpy as np
from PIL import Image


def _timelapse_scene(tmp_path, make_synthetic_scene):
    from stillwave.params import Params
    from stillwave.scene import create_scene

    photo, mask, refl = make_synthetic_scene(96, 64)
    paths = {}
    for name, img in (("photo", photo), ("mask", mask), ("reflection", refl)):
        paths[name] = tmp_path / f"{name}.png"
        Image.fromarray(img).save(paths[name])
    scene = create_scene(paths["photo"], tmp_path / "tl", mask_path=paths["mask"], reflection_path=paths["reflection"])
    look1_photo = (255 - photo).astype(np.uint8)  # a look that differs everywhere
    look1_refl = np.zeros_like(refl)
    look1_refl[..., 0] = 250  # a red reflection texture
    scene.set_look(1, photo=look1_photo, reflection=look1_refl, source="test")
    p0 = Params()
    p1 = p0.replace(oc_r=0.3, oc_g=0.5, oc_b=0.4)
    scene.set_timelapse([{"name": "photo"}, {"name": "red"}], [p0, p1], source="test")
    return scene, photo, mask, look1_photo


def _still(scene, out, *extra):
    from stillwave.cli import main

    assert main(["render", str(scene.root), "-o", str(out), "--size", "96x64", "--grid", "64", "--quiet", *extra]) == 0
    return np.asarray(Image.open(out).convert("RGB")).astype(np.int16)


def test_render_index_uses_the_looks_photo_and_texture(tmp_path, make_synthetic_scene):
    from stillwave.render import StillSettings, render_still

    scene, photo, mask, look1_photo = _timelapse_scene(tmp_path, make_synthetic_scene)
    land = mask < 128
    land[int(0.45 * mask.shape[0]):] = False  # well above the shore: the photo itself, no water
    s0 = _still(scene, tmp_path / "look0.png")
    s1 = _still(scene, tmp_path / "look1.png", "--index", "1")
    s_last = _still(scene, tmp_path / "last.png", "--index", "-1")
    assert np.abs(s0[land] - photo[land]).mean() < 3
    assert np.abs(s1[land] - look1_photo[land]).mean() < 3  # look 1's photo, not the scene's
    assert np.array_equal(s1, s_last)  # -1 is the last look
    # the water too: look 1's set with look 1's texture, not with look 0's photo and texture
    old = tmp_path / "old.png"
    render_still(scene, old, StillSettings(size=(96, 64), grid=64), params=scene.params()[1])
    water = mask >= 128
    s_old = np.asarray(Image.open(old).convert("RGB")).astype(np.int16)
    assert np.abs(s1[water] - s_old[water]).mean() > 5
    assert s1[water][:, 0].mean() > s_old[water][:, 0].mean()  # the red texture shows in the water


def test_render_index_zero_of_a_plain_scene_is_unchanged(tmp_path, make_synthetic_scene):
    """A scene without looks (one set, `--params FILE --index i` included) keeps the scene's images."""
    import json

    from stillwave.params import Params, params_to_demo

    scene, photo, mask, _ = _timelapse_scene(tmp_path, make_synthetic_scene)
    pf = tmp_path / "three.json"
    pf.write_text(json.dumps([params_to_demo(Params())] * 3))
    # index 2 of the file, on a scene of 2 sets: the set from the file, images of look 2 % 2 = 0
    s = _still(scene, tmp_path / "f.png", "--params", str(pf), "--index", "2")
    land = mask < 128
    land[int(0.45 * mask.shape[0]):] = False
    assert np.abs(s[land] - photo[land]).mean() < 3
