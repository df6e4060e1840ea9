"""timelapse --resume keeps a look only when it was made from the same --ref / --preset (fake
segment, texture and fit stages: fast)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import stillwave.fit
import stillwave.reflect
import stillwave.segment
from stillwave.params import Params
from stillwave.scene import FIT_BEST_FILE
from stillwave.timelapse.looks import TimelapseSettings, timelapse


@pytest.fixture
def fits(monkeypatch):
    calls = []

    def segment_scene(scene, settings=None, *, mask=None, progress=None):
        h, w = scene.size[1], scene.size[0]
        m = np.zeros((h, w), np.uint8)
        m[h // 2:] = 255
        scene.set_mask(m, source="fake")

    def reflect_scene(scene, settings=None):
        scene.set_reflection(scene.photo(), source="fake")

    def fit_scene(scene, settings=None):
        calls.append(Path(scene.root).name)
        scene.set_params(Params(windspeed=3.0 + len(calls)), source="fake")
        Image.new("RGB", (4, 4)).save(scene.file(FIT_BEST_FILE))
        scene.set_fit({"energy": 0.5})

    monkeypatch.setattr(stillwave.segment, "segment_scene", segment_scene)
    monkeypatch.setattr(stillwave.reflect, "reflect_scene", reflect_scene)
    monkeypatch.setattr(stillwave.fit, "fit_scene", fit_scene)
    return calls


def test_resume_refits_a_look_whose_preset_changed(tmp_path, fits):
    y, x = np.mgrid[0:48, 0:64]
    a = np.stack([x * 3 % 256, y * 4 % 256, 80 + (x + y) % 120], -1).astype(np.uint8)
    Image.fromarray(a).save(tmp_path / "p.png")
    out = tmp_path / "tl"
    base = dict(video=False, viewer=False, max_evals=2)
    timelapse(tmp_path / "p.png", out, TimelapseSettings(presets=("dusk",), **base))
    assert fits == ["tl", "look_1"]
    fits.clear()
    timelapse(tmp_path / "p.png", out, TimelapseSettings(presets=("dusk",), resume=True, **base))
    assert fits == []  # both looks kept
    timelapse(tmp_path / "p.png", out, TimelapseSettings(presets=("night",), resume=True, **base))
    assert fits == ["look_1"]  # look 1 is now another look: made and fitted again
