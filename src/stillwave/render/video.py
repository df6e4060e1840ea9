"""Seamless loops and stills: frames from the renderer, written atomically.

A loop of ``seconds`` at ``fps`` renders frames at t = k T / N (k = 0 .. N-1) with the renderer's
loop period T = seconds, so the frame after the last is frame 0 again.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from ..errors import InputError
from ..io import atomic_path, save_png
from ..params import Params
from . import RenderSettings, SceneImages, render_frame

VIDEO_FORMATS = (".mp4", ".webm", ".gif", ".webp")
STILL_FORMATS = (".png",)


def fit_window(photo_size: tuple[int, int], out_size: tuple[int, int]) -> tuple[float, float, float, float]:
    """The largest centred window of the frame with the output's aspect (a centre crop)."""
    pw, ph = photo_size
    ow, oh = out_size
    pa, oa = pw / ph, ow / oh
    if abs(pa - oa) / pa < 1e-3:
        return (0.0, 0.0, 1.0, 1.0)
    if oa > pa:  # output wider: crop top and bottom
        frac = pa / oa
        return (0.0, (1 - frac) / 2, 1.0, (1 + frac) / 2)
    frac = oa / pa
    return ((1 - frac) / 2, 0.0, (1 + frac) / 2, 1.0)


def default_size(photo_size: tuple[int, int], longest: int = 1920) -> tuple[int, int]:
    """The photo's size, scaled down so its longest side is at most ``longest``, even sides."""
    w, h = photo_size
    s = min(1.0, longest / max(w, h))
    return max(2, int(round(w * s / 2)) * 2), max(2, int(round(h * s / 2)) * 2)


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 1920x1080") from None
    if not (16 <= w <= 16384 and 16 <= h <= 16384):
        raise InputError(f"--size {text!r}: each side must be between 16 and 16384 pixels")
    return w, h


def images_for_output(images: SceneImages, size: tuple[int, int], window: Sequence[float]) -> SceneImages:
    """The scene's images resampled (area filter) to the resolution the output needs, never up."""
    x0, y0, x1, y1 = window
    need_w = int(math.ceil(size[0] / (x1 - x0)))
    need_h = int(math.ceil(size[1] / (y1 - y0)))
    w, h = images.size
    if need_w >= w or need_h >= h:
        return images
    s = max(need_w / w, need_h / h)
    return images.resized(max(2, int(round(w * s))), max(2, int(round(h * s))))


def loop_times(seconds: float, fps: float) -> np.ndarray:
    n = int(round(seconds * fps))
    if n < 2:
        raise InputError(f"a loop needs at least 2 frames; {seconds} s at {fps} fps gives {n}")
    return np.arange(n) * (seconds / n)


def iter_loop_frames(
    images: SceneImages,
    params: Params,
    *,
    seconds: float,
    fps: float,
    size: tuple[int, int],
    settings: RenderSettings,
    balls: Sequence = (),
) -> Iterator[np.ndarray]:
    window = fit_window(images.size, size)
    imgs = images_for_output(images, size, window)
    st = replace(settings, loop_seconds=float(seconds))
    for t in loop_times(seconds, fps):
        yield render_frame(imgs, params, float(t), size=size, window=window, settings=st, balls=balls)


#: Quantiser of the frames on either side of the loop's wrap in an .mp4 (mp4_loop_params).
SEAM_QP = 6
#: How many frames before the wrap are encoded at SEAM_QP.
SEAM_FRAMES = 4


def mp4_loop_params(n_frames: int) -> str:
    """x264 options of a seamless .mp4 loop of n_frames: one keyframe (the first frame; no
    scene-cut keyframes) and the wrap's two sides, the keyframe and the last SEAM_FRAMES frames,
    at a fine fixed quantiser (SEAM_QP), the rest at the file's constant quality.

    Between two P-frames the coding noise is mostly carried over (the encoder codes the change);
    at the wrap the player goes from the last P-frame to the keyframe, whose noise is drawn
    afresh, and at crf 18 the step from the last frame to the first was 1.41x the median step of
    the bundled example's loop: a pop every time it wraps. With both sides nearly free of coding
    noise the wrap is a step like any other (tests/render/test_video.py measures it)."""
    if n_frames < 2 * SEAM_FRAMES + 2:
        return f"keyint={max(n_frames, 1)}:scenecut=0"
    return (f"keyint={n_frames}:scenecut=0:"
            f"zones=0,0,q={SEAM_QP}/{n_frames - SEAM_FRAMES},{n_frames - 1},q={SEAM_QP}")


def write_video(
    path: str | os.PathLike,
    frames: Iterator[np.ndarray],
    *,
    size: tuple[int, int],
    fps: float,
    n_frames: int,
    progress: Callable[[int], None] | None = None,
) -> None:
    """Write frames to .mp4 (H.264, yuv420p), .webm (VP9), .gif or .webp, atomically."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in VIDEO_FORMATS:
        raise InputError(f"unsupported video format {ext!r}; use one of {', '.join(VIDEO_FORMATS)} (or .png for a still)")
    w, h = size
    if ext in (".mp4", ".webm") and (w % 2 or h % 2):
        raise InputError(f"{ext} with yuv420p needs even width and height, got {w}x{h}")
    with atomic_path(path) as tmp:
        if ext in (".mp4", ".webm"):
            import imageio_ffmpeg

            if ext == ".mp4":
                codec, params = "libx264", ["-preset", "medium", "-crf", "18", "-x264-params", mp4_loop_params(n_frames),
                                            "-movflags", "+faststart"]
            else:
                codec, params = "libvpx-vp9", ["-b:v", "0", "-crf", "32", "-row-mt", "1"]
            writer = imageio_ffmpeg.write_frames(
                str(tmp), (w, h), fps=fps, codec=codec, pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
                macro_block_size=1, output_params=params, ffmpeg_log_level="error",
            )
            writer.send(None)
            try:
                for i, f in enumerate(frames):
                    writer.send(np.ascontiguousarray(f))
                    if progress:
                        progress(i)
            finally:
                writer.close()
        else:
            from PIL import Image

            ims = []
            for i, f in enumerate(frames):
                ims.append(Image.fromarray(f))
                if progress:
                    progress(i)
            duration = int(round(1000 / fps))
            if ext == ".gif":
                pal = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=255) for im in ims]
                pal[0].save(tmp, format="GIF", save_all=True, append_images=pal[1:], duration=duration, loop=0, disposal=1)
            else:
                ims[0].save(tmp, format="WEBP", save_all=True, append_images=ims[1:], duration=duration, loop=0, quality=85)


def write_still(path: str | os.PathLike, frame: np.ndarray) -> None:
    save_png(path, frame)
