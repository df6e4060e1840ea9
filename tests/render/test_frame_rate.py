"""Frame rates: positive and at most MAX_FPS, checked by every command before any work (a typo such
as --fps 1000 would otherwise render 8000 frames of an 8-s loop)."""

from __future__ import annotations

import math

import pytest

from stillwave.errors import InputError
from stillwave.render.settings import MAX_FPS, check_rate


@pytest.mark.parametrize("seconds, fps", [(8, 30), (1, MAX_FPS), (0.5, 0.5)])
def test_ordinary_rates_pass(seconds, fps):
    check_rate(seconds, fps)


@pytest.mark.parametrize("seconds, fps, words", [
    (8, 1000, "at most 120 frames per second"), (8, 0, "must be positive"), (0, 30, "must be positive"),
    (8, math.nan, "must be positive"), (8, math.inf, "at most 120")])
def test_bad_rates_say_why(seconds, fps, words):
    with pytest.raises(InputError, match=words):
        check_rate(seconds, fps)


def test_the_message_counts_the_frames():
    with pytest.raises(InputError, match="8000 frames"):
        check_rate(8, 1000)


def test_every_entry_point_refuses_1000_fps(tmp_path, make_synthetic_scene, capsys):
    from PIL import Image

    from stillwave.cli import main
    from stillwave.animation import AnimateSettings, animate
    from stillwave.render.output import VideoSettings, render_video
    from stillwave.timelapse.video import TimelapseVideoSettings
    from stillwave.scene import create_scene
    from stillwave.timelapse.looks import TimelapseSettings

    photo, mask, refl = make_synthetic_scene(64, 48, shore=0.5)
    for name, a in (("p.png", photo), ("m.png", mask), ("r.png", refl)):
        Image.fromarray(a).save(tmp_path / name)
    scene = create_scene(tmp_path / "p.png", tmp_path / "scene", mask_path=tmp_path / "m.png",
                         reflection_path=tmp_path / "r.png")
    scene_dir = tmp_path / "scene"
    before = sorted(p.name for p in scene_dir.iterdir())
    with pytest.raises(InputError, match="at most 120"):
        render_video(scene, tmp_path / "loop.mp4", VideoSettings(fps=1000))
    with pytest.raises(InputError, match="at most 120"):
        animate(tmp_path / "p.png", tmp_path / "run", AnimateSettings(fps=1000))
    with pytest.raises(InputError, match="at most 120"):
        TimelapseVideoSettings(fps=1000).validate()
    with pytest.raises(InputError, match="at most 120"):
        TimelapseSettings(presets=("dusk",), fps=1000).validate()
    assert main(["render", str(scene_dir), "-o", str(tmp_path / "loop.mp4"), "--fps", "1000"]) == 2
    assert "at most 120" in capsys.readouterr().err
    assert not (tmp_path / "loop.mp4").exists() and not (tmp_path / "run").exists()
    assert sorted(p.name for p in scene_dir.iterdir()) == before
