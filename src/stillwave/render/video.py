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


def output_resolution(photo_size: tuple[int, int], size: tuple[int, int], window: Sequence[float]) -> tuple[int, int] | None:
    """The resolution (w, h) the scene's images are shrunk to for an output of ``size`` showing
    ``window`` of the frame (images_for_output); None where they are no larger than needed."""
    x0, y0, x1, y1 = window
    need_w = int(math.ceil(size[0] / (x1 - x0)))
    need_h = int(math.ceil(size[1] / (y1 - y0)))
    w, h = photo_size
    if need_w >= w or need_h >= h:
        return None
    s = max(need_w / w, need_h / h)
    return max(2, int(round(w * s))), max(2, int(round(h * s)))


def images_for_output(images: SceneImages, size: tuple[int, int], window: Sequence[float]) -> SceneImages:
    """The scene's images resampled (area filter) to the resolution the output needs, never up."""
    res = output_resolution(images.size, size, window)
    return images if res is None else images.resized(*res)


def loop_times(seconds: float, fps: float) -> np.ndarray:
    n = int(round(seconds * fps))
    if n < 2:
        raise InputError(f"a loop needs at least 2 frames; {seconds} s at {fps} fps gives {n}")
    return np.arange(n) * (seconds / n)


#: Frames rendered ahead per frame thread (parallel_frames).
FRAMES_AHEAD = 2


def parallel_frames(render: Callable[[int], np.ndarray], n: int, workers: int | None = None) -> Iterator[np.ndarray]:
    """render(k) for k = 0 .. n-1, yielded in order, computed by ``workers`` threads (default:
    numba's thread count) that each render whole frames on one core.

    A frame's kernels are a dozen short parallel regions; while the video encoder (another
    process) takes CPU too, a region waits for its slowest thread, and the renderer's two
    threads use about 35 % more CPU per frame than one thread (docs/TIMELAPSE.md).
    Frames side by side need no such waiting. The kernels release the GIL (nogil). Frame 0 is
    rendered first in this thread, with numba's own threads (it loads the kernels and starts
    numba's threading layer); with one thread, n < 3 or numba's 'workqueue' layer (not safe for
    launches from several threads) every frame is rendered here, one after the other. The
    frames are the same either way (each is computed by the same code on its own)."""
    import numba

    if n <= 0:
        return
    w = numba.get_num_threads() if workers is None else int(workers)
    yield render(0)
    if w < 2 or n < 3 or numba.threading_layer() == "workqueue":
        for k in range(1, n):
            yield render(k)
        return
    from collections import deque
    from concurrent.futures import ThreadPoolExecutor

    from .frames import single_threaded_renders

    with ThreadPoolExecutor(w, initializer=single_threaded_renders, thread_name_prefix="stillwave-frame") as pool:
        pending: deque = deque()
        nxt = 1
        try:
            while nxt < n or pending:
                while nxt < n and len(pending) < FRAMES_AHEAD * w:
                    pending.append(pool.submit(render, nxt))
                    nxt += 1
                yield pending.popleft().result()
        finally:
            for f in pending:
                f.cancel()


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
    times = loop_times(seconds, fps)
    # frame 0 (rendered first, alone) fills imgs' resampled-photo cache that every frame reads
    yield from parallel_frames(
        lambda k: render_frame(imgs, params, float(times[k]), size=size, window=window, settings=st, balls=balls),
        len(times))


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
                _feed_encoder(writer, frames, progress)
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


#: Frames rendered ahead of the encoder's pipe (each 3 W H bytes).
ENCODER_QUEUE = 2


def _feed_encoder(writer, frames: Iterator[np.ndarray], progress: Callable[[int], None] | None) -> None:
    """Send the frames to the encoder's pipe from a second thread, so that the next frame renders
    while one is being written (a pipe write of a frame took ~5 ms per 640x360 frame, 5 % of
    a frame's time, with the renderer's threads idle; the write releases the GIL). The frames
    reach the encoder in order; an error or an interrupt in either thread stops both and is
    raised here (write_video's atomic_path then leaves nothing behind)."""
    import queue
    import threading

    q: "queue.Queue" = queue.Queue(maxsize=ENCODER_QUEUE)
    stop = threading.Event()
    failed: list[BaseException] = []
    done = object()

    def send() -> None:
        try:
            while True:
                f = q.get()
                if f is done:
                    return
                if not failed:
                    writer.send(f)
        except BaseException as e:  # noqa: BLE001 - handed to the main thread
            failed.append(e)
            stop.set()
            while q.get() is not done:  # keep draining: the main thread must never block on put
                pass

    th = threading.Thread(target=send, name="stillwave-encoder", daemon=True)
    th.start()
    try:
        for i, f in enumerate(frames):
            if stop.is_set():
                break
            q.put(np.ascontiguousarray(f))
            if progress:
                progress(i)
    finally:
        q.put(done)
        th.join()
    if failed:
        raise failed[0]


def write_still(path: str | os.PathLike, frame: np.ndarray) -> None:
    save_png(path, frame)
