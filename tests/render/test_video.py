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


def _steps(frames):
    n = len(frames)
    return np.array([np.abs(frames[(i + 1) % n].astype(int) - frames[i].astype(int)).mean() for i in range(n)])


@pytest.mark.parametrize("ext", [".mp4", ".webm"])
def test_encoded_wrap_is_as_smooth_as_any_step(tmp_path, make_synthetic_scene, ext):
    """The step from the last decoded frame to the first (what a player shows when the loop
    wraps) is at most 1.1x the median step between neighbouring frames. The loop's frames are
    rotated so that its own (unencoded) wrap step is its median step: what is measured is the
    encoder's. At crf 18 without mp4_loop_params (x264 keyint=250) the .mp4 wrap was 1.45x its median step."""
    from stillwave.render import RenderSettings, SceneImages
    from stillwave.render.video import iter_loop_frames, write_video
    from stillwave.params import Params

    ph, m, rf = make_synthetic_scene(256, 160, shore=0.45)
    images = SceneImages.from_arrays(ph, m, rf)
    raw = np.stack(list(iter_loop_frames(images, Params(height=3.0, angle=82.0, fov=50.0), seconds=2.0, fps=24.0,
                                         size=(256, 160), settings=RenderSettings(grid=128))))
    d = _steps(raw)
    k = int(np.argmin(np.abs(d - np.median(d))))
    raw = np.roll(raw, -(k + 1), axis=0)  # raw step k (median) is now the wrap
    d = _steps(raw)
    assert abs(d[-1] / np.median(d[:-1]) - 1.0) < 0.03
    out = tmp_path / f"loop{ext}"
    write_video(out, iter(raw), size=(256, 160), fps=24.0, n_frames=len(raw))
    gen = imageio_ffmpeg.read_frames(str(out))
    meta = next(gen)
    dec = np.stack([np.frombuffer(b, np.uint8).reshape(160, 256, 3) for b in gen])
    assert len(dec) == len(raw)
    e = _steps(dec)
    ratio = e[-1] / np.median(e[:-1])
    print(f"{ext}: wrap step {e[-1]:.3f}, median step {np.median(e[:-1]):.3f} levels, ratio {ratio:.3f}")
    assert ratio <= 1.1


def test_frames_side_by_side_are_the_frames_one_by_one(make_synthetic_scene):
    """video.parallel_frames: frames rendered by two threads (one core each) come out in order
    and are the frames rendered one after the other, bit for bit (the tabulated spectrum and the
    scratch buffers are per thread)."""
    from stillwave.params import Params
    from stillwave.render import RenderSettings, SceneImages, render_frame
    from stillwave.render.video import loop_times, parallel_frames

    photo, mask, refl = make_synthetic_scene(96, 54, shore=0.5)
    imgs = SceneImages.from_arrays(photo, mask, refl)
    rs = RenderSettings(grid=64, loop_seconds=2.0)
    p = Params(windspeed=9.0, height=8.0, angle=80.0)
    times = loop_times(2.0, 6)

    def one(k):
        return render_frame(imgs, p, float(times[k]), size=(96, 54), settings=rs)

    serial = [one(k) for k in range(len(times))]
    side = list(parallel_frames(one, len(times), workers=2))
    assert len(side) == len(serial) == 12
    assert all(np.array_equal(a, b) for a, b in zip(side, serial))
    assert not all(np.array_equal(serial[0], f) for f in serial[1:])  # the waves move: the order is tested


def test_a_failing_frame_stops_the_video_and_leaves_no_file(tmp_path):
    """An error while frames render side by side reaches the caller; write_video leaves nothing."""
    from stillwave.render.video import parallel_frames, write_video

    def one(k):
        if k == 7:
            raise RuntimeError("frame 7 failed")
        return np.full((32, 48, 3), k * 10, np.uint8)

    out = tmp_path / "v.mp4"
    with pytest.raises(RuntimeError, match="frame 7"):
        write_video(out, parallel_frames(one, 20, workers=2), size=(48, 32), fps=10, n_frames=20)
    assert not out.exists() and not list(tmp_path.iterdir())
    assert [int(f[0, 0, 0]) for f in parallel_frames(one, 7, workers=2)] == [k * 10 for k in range(7)]
