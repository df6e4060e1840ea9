"""The render stage as Python calls: a seamless loop or a still of a scene, written atomically.

    from stillwave.render import render_video, render_still, VideoSettings, StillSettings
    render_video(scene, "loop.mp4", VideoSettings(seconds=4, fps=24, size=(640, 360)))
    render_still(scene, "t1.png", StillSettings(time=1.0))

``params`` (default: the scene's parameter set ``settings.index``, else the defaults) is what is
rendered; the settings say how. The scene's images are shrunk to the resolution the output needs
before anything is computed from them, so a 16000x9000 photo rendered at 1080p costs 1080p memory.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..errors import InputError
from ..io import newer
from ..params import Params
from ..scene import Scene, as_scene
from . import SceneImages, render_frame
from .balls import check_balls_on_water
from .camera import Camera
from .settings import StillSettings, VideoSettings
from .video import (STILL_FORMATS, VIDEO_FORMATS, default_size, fit_window, images_for_output, iter_loop_frames,
                    loop_times, write_still, write_video)

__all__ = ["VideoSettings", "StillSettings", "RenderOutput", "render_video", "render_still", "video_is_current", "scene_images",
           "scene_params"]

@dataclass(frozen=True)
class RenderOutput:
    """What render_video / render_still wrote."""

    path: Path
    size: tuple[int, int]
    frames: int
    seconds: float
    """time it took"""


def scene_images(scene: Scene, *, max_size: tuple[int, int] | None = None,
                 notify: Callable[[str], None] | None = None, index: int = 0) -> SceneImages:
    """The scene's photo, mask and reflection texture (a mirrored stand-in when none exists yet,
    said through ``notify``), shrunk (area filter) to fit ``max_size`` first. ``index``: a
    time-lapse look's own photo and texture (Scene.look_photo; the scene's where it has none)."""
    import cv2

    photo = scene.look_photo(index)
    w, h = photo.shape[1], photo.shape[0]
    scale = 1.0
    if max_size is not None:
        scale = min(1.0, max(max_size[0] / w, max_size[1] / h))
    small = (max(2, int(round(w * scale))), max(2, int(round(h * scale))))

    def shrink(a):
        return a if scale >= 1.0 else cv2.resize(a, small, interpolation=cv2.INTER_AREA)

    photo = shrink(photo)
    mask = shrink(scene.mask())
    if scene.has("reflection") or scene.has_look("reflection", index):
        refl = shrink(scene.look_reflection(index))
    else:
        from .textures import mirror_texture

        if notify:
            notify("note: no reflection texture yet (run `stillwave reflect`); using the photo mirrored at the shore")
        refl = mirror_texture(photo, mask)
    return SceneImages.from_arrays(photo, mask, refl)


def scene_params(scene: Scene, index: int = 0) -> Params:
    """The scene's parameter set ``index``, or the defaults when it has none yet."""
    plist = scene.params()
    if not plist:
        return Params()
    if not -len(plist) <= index < len(plist):
        raise InputError(f"--index {index}: there are only {len(plist)} parameter set(s)")
    return plist[index]


def _prepare(scene, out, settings, allowed, params, notify):
    out = Path(out)
    if not out.parent.exists():
        raise InputError(f"output folder does not exist: {out.parent}")
    if out.is_dir():
        raise InputError(f"output {out} is a folder; give a file name such as {out / 'loop.mp4'}")
    if out.suffix.lower() not in allowed:
        raise InputError(f"output {out}: use {', '.join(allowed)}")
    scene = as_scene(scene)
    if params is None:
        params = scene_params(scene, settings.index)
    size = tuple(settings.size) if settings.size else default_size(scene.size)
    rs = settings.render_settings()
    window = fit_window(scene.size, size)
    need = (int(size[0] / (window[2] - window[0]) + 1), int(size[1] / (window[3] - window[1]) + 1))
    n_sets = len(scene.params())  # set i is shown with look i's photo and texture (a time-lapse's)
    images = scene_images(scene, max_size=need, notify=notify, index=settings.index % n_sets if n_sets else 0)
    balls = tuple(scene.balls() if settings.balls is None else settings.balls)
    if balls:
        check_balls_on_water(balls, images.mask, Camera.from_params(params, images.aspect))
    return out, params, size, rs, images, balls


def video_is_current(path: str | Path, n_frames: int, size: tuple[int, int] | None, *inputs: Path) -> bool:
    """Whether ``path`` is a complete loop newer than ``inputs``: it opens and has ``n_frames``
    frames of ``size``."""
    path = Path(path)
    if not newer(path, *inputs) or path.stat().st_size == 0:
        return False
    try:
        import imageio_ffmpeg

        gen = imageio_ffmpeg.read_frames(str(path))
        meta = gen.__next__()
        n = sum(1 for _ in gen)
        if size is not None and tuple(meta["size"]) != tuple(size):
            return False
        return n == n_frames
    except Exception:
        return False


def render_still(scene: Scene | str | Path, out: str | Path, settings: StillSettings = StillSettings(), *,
                 params: Params | None = None, notify: Callable[[str], None] | None = None) -> RenderOutput:
    """Render one still (.png) of the scene's water at ``settings.time``."""
    out, params, size, rs, images, balls = _prepare(scene, out, settings, STILL_FORMATS, params, notify)
    t0 = time.perf_counter()
    window = fit_window(images.size, size)
    imgs = images_for_output(images, size, window)
    frame = render_frame(imgs, params, settings.time, size=size, window=window, settings=rs, balls=balls)
    write_still(out, frame)
    return RenderOutput(out, size, 1, time.perf_counter() - t0)


def render_video(scene: Scene | str | Path, out: str | Path, settings: VideoSettings = VideoSettings(), *,
                 params: Params | None = None, progress: bool = False,
                 notify: Callable[[str], None] | None = None) -> RenderOutput:
    """Render a seamless loop (.mp4 H.264 yuv420p, .webm, .gif, .webp) of the scene's water.
    .mp4 and .webm need even sides: an odd side is made one pixel smaller (said through ``notify``).
    ``progress``: a tqdm bar on stderr."""
    out, params, size, rs, images, balls = _prepare(scene, out, settings, VIDEO_FORMATS, params, notify)
    ext = out.suffix.lower()
    t0 = time.perf_counter()
    if ext in (".mp4", ".webm") and (size[0] % 2 or size[1] % 2):
        size = (size[0] - size[0] % 2, size[1] - size[1] % 2)
        if notify:
            notify(f"note: {ext} needs even sides; rendering {size[0]}x{size[1]}")
    n = len(loop_times(settings.seconds, settings.fps))
    frames = iter_loop_frames(images, params, seconds=settings.seconds, fps=settings.fps, size=size, settings=rs,
                              balls=balls)
    bar = None
    if progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=n, unit="frame", desc=f"render {out.name}", file=sys.stderr)
    try:
        write_video(out, frames, size=size, fps=settings.fps, n_frames=n,
                    progress=(lambda i: bar.update(1)) if bar else None)
    finally:
        if bar:
            bar.close()
    return RenderOutput(out, size, n, time.perf_counter() - t0)
