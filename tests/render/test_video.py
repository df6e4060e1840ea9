"""`stillwave render` writes real, seamless videos and stills."""

from __future__ import annotations

import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from stillwave.scene import create_scene


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory, make_synthetic_scene):
    d = tmp_path_factory.mktemp("video")
    photo, mask, refl = make_synthetic_scene(160, 96, shore=0.5)
    Image.fromarray(photo).save(d / "p.png")
    Image.fromarray(mask).save(d / "m.png")
    Image.fromarray(refl).save(d / "r.png")
    create_scene(d / "p.png", d / "scene", mask_path=d / "m.png", reflection_path=d / "r.png")
    return d / "scene"


def _render(scene, out, *extra):
    r = subprocess.run(
        [sys.executable, "-m", "stillwave", "render", str(scene), "-o", str(out), "--quiet", "--grid", "64", *extra],
        capture_output=True, text=True, timeout=600,
    )
    assert r.returncode == 0, r.stderr
    return r


@pytest.mark.parametrize("ext", [".mp4", ".webm"])
def test_video_files_read_back(scene_dir, tmp_path, ext):
    out = tmp_path / f"loop{ext}"
    _render(scene_dir, out, "--seconds", "1", "--fps", "8", "--size", "160x96", "--set", "windspeed=9")
    gen = imageio_ffmpeg.read_frames(str(out))
    meta = next(gen)
    frames = [np.frombuffer(f, np.uint8).reshape(96, 160, 3) for f in gen]
    assert tuple(meta["size"]) == (160, 96)
    assert len(frames) == 8
    assert np.abs(frames[0].astype(int) - frames[4]).mean() > 0.5  # the water moves
    if ext == ".mp4":
        probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(out)], capture_output=True, text=True).stderr
        assert "h264" in probe and "yuv420p" in probe


@pytest.mark.parametrize("ext", [".gif", ".webp"])
def test_animated_images(scene_dir, tmp_path, ext):
    out = tmp_path / f"loop{ext}"
    _render(scene_dir, out, "--seconds", "0.5", "--fps", "8", "--size", "80x48")
    im = Image.open(out)
    assert im.size == (80, 48) and im.n_frames == 4


def test_still_png_and_other_aspect(scene_dir, tmp_path):
    out = tmp_path / "still.png"
    _render(scene_dir, out, "--time", "2.5", "--size", "120x40")
    assert Image.open(out).size == (120, 40)


def test_bad_output_names(scene_dir, tmp_path):
    for name in ("x.avi", "nodir/x.mp4"):
        r = subprocess.run([sys.executable, "-m", "stillwave", "render", str(scene_dir), "-o", str(tmp_path / name)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 2 and "Traceback" not in r.stderr and "error" in r.stderr
