"""A seeded two-look time-lapse at a tiny size, end to end: one mask, a texture and a
fit per look, the median geometry in every set, per-look colours, the demo-format list, the
cross-faded loop and the viewer with both sets."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image


def test_two_looks_end_to_end(tmp_path, make_synthetic_scene, monkeypatch):
    from stillwave.params import load_params_file
    from stillwave.scene import Scene
    from stillwave.timelapse import GEOMETRY_NAMES, TimelapseSettings, timelapse

    photo, mask, _ = make_synthetic_scene(160, 96)
    pp, mp = tmp_path / "photo.png", tmp_path / "mask.png"
    Image.fromarray(photo).save(pp)
    Image.fromarray(mask).save(mp)
    ref = np.zeros((40, 50, 3), np.uint8)
    ref[:20] = (250, 150, 60)
    ref[20:] = (90, 40, 30)
    rp = tmp_path / "sunset.png"
    Image.fromarray(ref).save(rp)
    out = tmp_path / "tl"
    s = TimelapseSettings(refs=(rp,), mask=mp, budget_seconds=60, max_evals=3, seed=3, size=(64, 40), fps=4,
                          seconds_per_look=1.0, hold=0.25, reflect_work_size=224)
    import stillwave.reflect as reflect

    real, calls = reflect.reflect_scene, []
    monkeypatch.setattr(reflect, "reflect_scene", lambda *a, **k: calls.append(1) or real(*a, **k))
    res = timelapse(pp, out, s)
    assert len(calls) == 1  # --textures map (the default): the network runs on the photo only

    scene = Scene.open(out)
    sets = scene.params()
    assert len(sets) == 2 and [lk["name"] for lk in scene.looks] == ["photo", "sunset"]
    for n in GEOMETRY_NAMES:  # the geometry is the median, equal in every look
        assert getattr(sets[0], n) == getattr(sets[1], n)
    assert not np.allclose(sets[0].water_color, sets[1].water_color)  # the colours follow the look
    assert scene.has_look("photo", 1) and scene.has_look("reflection", 1)
    assert scene.look_photo(1).shape == photo.shape
    assert not np.array_equal(scene.look_photo(1), photo)
    from stillwave.timelapse.regions import region_map

    # look 1's map (seed + index), as the pipeline's default (--transfer regions) makes it
    cmap = region_map(scene.photo(), scene.mask(), ref, seed=3 + 1)
    assert np.array_equal(scene.look_photo(1), cmap(scene.photo()))
    assert np.array_equal(scene.look_reflection(1), cmap(scene.reflection()))  # the same map moved the texture
    demo = json.loads((out / "timelapse.json").read_text())
    assert isinstance(demo, list) and len(demo) == 2 and "geometrySize" in demo[0] and len(demo[0]["sh"]) == 27
    assert len(load_params_file(str(out / "timelapse.json"))) == 2  # what `render --params` reads

    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(out / "timelapse.mp4"))
    meta = gen.__next__()
    assert tuple(meta["size"]) == (64, 40) and sum(1 for _ in gen) == 8
    html = (out / "viewer.html").read_text()
    data = json.loads(html.split('<script type="application/json" id="sw-data">', 1)[1].split("</script>", 1)[0])
    assert data["sets"] == [p.to_dict() for p in sets]  # the slider's sets
    assert len(data["photos"]) == 2 and len(data["reflections"]) == 2 and data["photos"][0] != data["photos"][1]
    assert res.summary()["looks"] == ["photo", "sunset"]
    assert "timelapse.mp4" in res.files and "viewer.html" in res.files

    # --resume keeps both looks' fits: the same sets again
    res2 = timelapse(pp, out, TimelapseSettings(**{**s.__dict__, "resume": True, "video": False, "viewer": False}))
    assert [p.to_dict() for p in res2.params] == [p.to_dict() for p in res.params]
