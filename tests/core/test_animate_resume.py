"""`animate`'s stage logic with fake stages (fast): --set is checked before any work, a late
refusal keeps the finished stages, and --resume redoes every stage downstream of a changed one
(make-style) and refuses another photo."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

import stillwave
import stillwave.fit
import stillwave.reflect
import stillwave.render
import stillwave.segment
import stillwave.viewer
from stillwave.errors import InputError, ParamError
from stillwave.io import newer
from stillwave.params import Params
from stillwave.animation import AnimateSettings, animate
from stillwave.scene import FIT_BEST_FILE, MASK_FILE, REFLECTION_FILE, VIDEO_FILE


@pytest.fixture
def fakes(monkeypatch):
    calls = []

    def segment_scene(scene, settings=None, *, mask=None, progress=None):
        calls.append("segment")
        h, w = scene.size[1], scene.size[0]
        m = np.zeros((h, w), np.uint8)
        m[h // 2:] = 255
        scene.set_mask(m, source="fake")

    def reflect_scene(scene, settings=None):
        calls.append("reflect")
        scene.set_reflection(scene.photo(), source="fake")
        return SimpleNamespace(reflection=scene.file(REFLECTION_FILE), size=scene.size, seconds=0.0)

    def fit_scene(scene, settings=None):
        calls.append("fit-resume" if settings.resume else "fit")
        scene.set_params(Params(windspeed=3.0), source="fake")
        Image.new("RGB", (4, 4)).save(scene.file(FIT_BEST_FILE))
        scene.set_fit({"energy": 0.5})

    def render_video(scene, out, settings=None, *, params=None, progress=False, notify=None):
        calls.append("render")
        Path(out).write_bytes(b"video")

    def build_viewer(scene, out, settings=None):
        calls.append("view")
        Path(out).write_text("<canvas>")

    monkeypatch.setattr(stillwave.segment, "segment_scene", segment_scene)
    monkeypatch.setattr(stillwave.reflect, "reflect_scene", reflect_scene)
    monkeypatch.setattr(stillwave.fit, "fit_scene", fit_scene)
    monkeypatch.setattr(stillwave.render, "render_video", render_video)
    monkeypatch.setattr(stillwave.viewer, "build_viewer", build_viewer)
    # a fake video is "complete" when it exists (the real check reads frames)
    monkeypatch.setattr(stillwave.render, "video_is_current", lambda path, n, size, *inputs: newer(path, *inputs))
    return calls


def _photo(tmp_path, name="p.png", flip=False):
    y, x = np.mgrid[0:60, 0:80]
    a = np.stack([x * 3 % 256, y * 4 % 256, (x + y) % 256], -1).astype(np.uint8)
    Image.fromarray(a[::-1].copy() if flip else a).save(tmp_path / name)
    return tmp_path / name


def _age(path: Path, seconds: float) -> None:
    t = path.stat().st_mtime - seconds
    os.utime(path, (t, t))


def test_a_misspelt_set_is_refused_before_any_stage(tmp_path, fakes):
    out = tmp_path / "o"
    with pytest.raises(ParamError):
        animate(_photo(tmp_path), out, AnimateSettings(sets=("windsped=3",)))
    assert fakes == [] and not out.exists()


def test_a_late_refusal_keeps_the_finished_stages(tmp_path, fakes, monkeypatch):
    def refuse(*a, **k):
        raise InputError("disk full")

    monkeypatch.setattr(stillwave.render, "render_video", refuse)
    out = tmp_path / "o"
    with pytest.raises(InputError) as ei:
        animate(_photo(tmp_path), out, AnimateSettings())
    assert (out / MASK_FILE).is_file() and (out / REFLECTION_FILE).is_file() and (out / FIT_BEST_FILE).is_file()
    assert any("--resume" in n for n in ei.value.__notes__)


def test_resume_redoes_what_is_downstream_of_a_change(tmp_path, fakes):
    photo, out = _photo(tmp_path), tmp_path / "o"
    animate(photo, out, AnimateSettings())
    assert fakes == ["segment", "reflect", "fit", "render", "view"]
    for f in (MASK_FILE, REFLECTION_FILE, FIT_BEST_FILE, VIDEO_FILE):  # make the outputs' order unambiguous
        _age(out / f, 100 - 10 * [MASK_FILE, REFLECTION_FILE, FIT_BEST_FILE, VIDEO_FILE].index(f))
    fakes.clear()
    animate(photo, out, AnimateSettings(resume=True))
    assert fakes == ["view"]  # everything kept
    # the mask changed since (a user refined it): texture, fit and video are redone, the fit from scratch
    os.utime(out / MASK_FILE)
    fakes.clear()
    animate(photo, out, AnimateSettings(resume=True))
    assert fakes == ["reflect", "fit", "render", "view"]
    # only the video is older than the fit: only the video is redone
    for f in (MASK_FILE, REFLECTION_FILE, FIT_BEST_FILE):
        _age(out / f, 200)
    _age(out / VIDEO_FILE, 300)
    fakes.clear()
    animate(photo, out, AnimateSettings(resume=True))
    assert fakes == ["render", "view"]


def test_resume_with_another_photo_is_refused(tmp_path, fakes):
    out = tmp_path / "o"
    animate(_photo(tmp_path), out, AnimateSettings())
    with pytest.raises(InputError, match="another photo"):
        animate(_photo(tmp_path, "q.png", flip=True), out, AnimateSettings(resume=True))
