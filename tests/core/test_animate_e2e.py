"""`stillwave animate` end to end on a small photo with tiny budgets: every output exists and is
valid, and the same seed gives the same parameters."""

from __future__ import annotations

import json
import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from stillwave.animation import example_photo
from stillwave.scene import Scene


@pytest.fixture(scope="module")
def small_photo(tmp_path_factory):
    d = tmp_path_factory.mktemp("e2e")
    im = Image.open(example_photo()).convert("RGB").resize((320, 200), Image.LANCZOS)
    im.save(d / "lake.jpg", quality=92)
    return d / "lake.jpg"


def _animate(photo, out, *extra):
    r = subprocess.run(
        [sys.executable, "-m", "stillwave", "animate", str(photo), "-o", str(out), "--seed", "3",
         "--budget-seconds", "900", "--max-evals", "60", "--seconds", "1", "--fps", "10", "--size", "320x200", *extra],
        capture_output=True, text=True, timeout=900,
    )
    assert r.returncode == 0, r.stderr[-4000:]
    return r


def _check_loop(frames, mask):
    """The loop's water moves, its land does not, and the last frame leads back to the first."""
    from scipy.ndimage import binary_erosion

    # away from the shoreline (the water's edge is blended, and H.264 smears a few pixels)
    water = binary_erosion(mask >= 255, iterations=3)
    land = binary_erosion(mask == 0, iterations=3)
    assert water.sum() > 500 and land.sum() > 500

    def d(a, b, where):
        return float(np.abs(a - b).max(axis=2)[where].mean())

    steps = [d(frames[i], frames[i + 1], water) for i in range(len(frames) - 1)]
    wrap = d(frames[-1], frames[0], water)
    half = d(frames[0], frames[len(frames) // 2], water)
    assert half > 1.0 and min(steps) > 0.25, (half, steps)  # the water moves, and in every frame
    # the step from the last frame back to the first is no larger than the ordinary steps. At 10 fps
    # the rough sea fitted to this photo with the MOSAIC mask decorrelates within one frame (steps
    # 5-22 levels, frames half a loop apart 17), so neither the median step nor "half a loop" is a
    # yardstick here; the seam itself is tested exactly in tests/render/test_physics.py
    # (test_time_loop_is_exact) and after encoding in tests/render/test_video.py.
    assert wrap <= 1.25 * max(steps), (wrap, steps)
    for f in frames[1:]:
        assert d(f, frames[0], land) < 1.0  # the land stays (up to the codec's noise)


@pytest.mark.slow
def test_animate_end_to_end(small_photo, tmp_path):
    out1, out2 = tmp_path / "a", tmp_path / "b"
    r = _animate(small_photo, out1)
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert set(summary["stages"]) >= {"scene", "segment", "reflect", "fit", "render"}
    s = Scene.open(out1)
    for f in ("scene.json", "mask.png", "reflection.png", "fit.jsonl", "fit.png", "best.png", "loop.mp4", "viewer.html"):
        assert (out1 / f).is_file() and (out1 / f).stat().st_size > 0, f
    assert Image.open(out1 / "mask.png").size == (320, 200)
    assert Image.open(out1 / "reflection.png").size == (320, 200)
    gen = imageio_ffmpeg.read_frames(str(out1 / "loop.mp4"))
    meta = next(gen)
    frames = [np.frombuffer(f, np.uint8).reshape(200, 320, 3).astype(np.int16) for f in gen]
    assert tuple(meta["size"]) == (320, 200) and len(frames) == 10
    _check_loop(frames, np.asarray(Image.open(out1 / "mask.png").convert("L")))
    assert "<canvas" in (out1 / "viewer.html").read_text()
    p1 = s.params()
    # --resume on a finished run keeps everything and does no work again
    r = _animate(small_photo, out1, "--resume")
    assert "kept" in r.stderr
    # the same seed, another folder: the same parameters
    _animate(small_photo, out2)
    assert Scene.open(out2).params() == p1
