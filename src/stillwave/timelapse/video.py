"""The time-lapse loop: one geometry, the looks' photos, textures, water colours and SH light
cross-faded in turn while the waves keep moving (paper §6, Fig. 9b; docs/TIMELAPSE.md).

    from stillwave.timelapse.video import render_timelapse, TimelapseVideoSettings
    render_timelapse(scene, "lake/timelapse.mp4", TimelapseVideoSettings(seconds_per_look=4, hold=1))

The video is ``n_looks * seconds_per_look`` long; look i is shown alone for ``hold`` seconds, then
fades (smoothstep) into look i+1, and the last look into the first, so the video loops. The waves
loop with the whole video's period, so frame N is frame 0 again in both colour and waves. The
geometry is the scene's first set's (a time-lapse scene's sets share it: the median).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numba as nb
import numpy as np

from ..errors import InputError
from ..render import RenderSettings, SceneImages, render_frame
from ..render.frames import _backdrop
from ..render.settings import check_rate
from ..render.video import (VIDEO_FORMATS, default_size, fit_window, images_for_output, loop_times, parallel_frames,
                            write_video)
from ..scene import Scene, as_scene

__all__ = ["TimelapseVideoSettings", "render_timelapse", "look_weights", "look_images", "render_look_still"]


@dataclass(frozen=True)
class TimelapseVideoSettings:
    size: tuple[int, int] | None = None
    """(width, height) (default: the photo's, longest side at most 1920); another aspect is centre-cropped"""
    seconds_per_look: float = 4.0
    hold: float = 1.0
    """seconds a look is shown alone before the fade to the next"""
    fps: float = 30.0
    seed: int = 0
    """seed of the wave phases"""
    grid: int = 512
    march_steps: int = 32

    def validate(self) -> None:
        check_rate(self.seconds_per_look, self.fps, "--seconds-per-look")
        if not 0 <= self.hold < self.seconds_per_look:
            raise InputError(f"--hold must be at least 0 and less than --seconds-per-look ({self.seconds_per_look:g})")


def look_weights(t: float, n_looks: int, seconds_per_look: float, hold: float) -> tuple[int, int, float]:
    """At time t: (look i, look j, weight of j) -- hold look i, then a smoothstep fade to j = i + 1
    (the last look fades into the first)."""
    total = n_looks * seconds_per_look
    t = float(t) % total
    i = min(int(t // seconds_per_look), n_looks - 1)
    u = t - i * seconds_per_look
    fade = seconds_per_look - hold
    x = 0.0 if u <= hold else min(1.0, (u - hold) / fade)
    return i, (i + 1) % n_looks, x * x * (3.0 - 2.0 * x)


def look_images(scene: Scene, index: int) -> SceneImages:
    """Look ``index``'s photo and reflection texture with the scene's mask."""
    return SceneImages.from_arrays(scene.look_photo(index), scene.mask(), scene.look_reflection(index))


def render_look_still(scene: Scene | str | Path, index: int, out: str | Path, *, size: tuple[int, int] | None = None,
                      t: float = 0.0, seed: int = 0, seconds: float = 8.0) -> Path:
    """A still (.png) of look ``index`` with its own photo, texture and parameter set."""
    from ..render.video import write_still

    scene = as_scene(scene)
    params = scene.params()[index]
    images = look_images(scene, index)
    size = tuple(size) if size else default_size(scene.size)
    window = fit_window(images.size, size)
    imgs = images_for_output(images, size, window)
    frame = render_frame(imgs, params, t, size=size, window=window,
                         settings=RenderSettings(seed=seed, loop_seconds=seconds))
    write_still(out, frame)
    return Path(out)


def _blend(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    """(1 - w) a + w b of two uint8 images, rounded: the float32 arithmetic of
    ``np.clip(a.astype(np.float32) * (1 - w) + b.astype(np.float32) * w + 0.5, 0, 255).astype(np.uint8)``
    (bit for bit, tests/timelapse), in one parallel pass without the float32 temporaries."""
    if w <= 0.0:
        return a
    if w >= 1.0:
        return b
    if a.shape != b.shape or a.dtype != np.uint8 or b.dtype != np.uint8:
        raise ValueError(f"_blend: two uint8 images of one shape expected, got {a.shape} {a.dtype} and {b.shape} {b.dtype}")
    out = np.empty_like(a)
    _blend_kernel(np.ascontiguousarray(a).reshape(-1), np.ascontiguousarray(b).reshape(-1), np.float32(1.0 - w),
                  np.float32(w), out.reshape(-1))
    return out


@nb.njit(cache=True, nogil=True, parallel=True)
def _blend_kernel(a, b, wa, wb, out):
    n = a.shape[0]
    chunk = 16384
    half = np.float32(0.5)
    for c in nb.prange((n + chunk - 1) // chunk):
        for k in range(c * chunk, min(n, (c + 1) * chunk)):
            x = np.float32(a[k]) * wa + np.float32(b[k]) * wb + half
            if x < np.float32(0.0):
                x = np.float32(0.0)
            elif x > np.float32(255.0):
                x = np.float32(255.0)
            out[k] = np.uint8(int(x))


def _looks_for_output(scene: Scene, n: int, size: tuple[int, int], window) -> list[SceneImages]:
    """Every look's images at the output's resolution: the same arrays as
    ``images_for_output(look_images(scene, i), size, window)``, but each image is shrunk before
    anything is computed from it and the mask (and so the march map) is read and prepared once:
    the looks share it."""
    import cv2

    from ..render.video import output_resolution

    res = output_resolution(scene.size, size, window)

    def shrink(a):
        if res is None or (a.shape[1], a.shape[0]) == res:
            return a
        interp = cv2.INTER_AREA if res[0] < a.shape[1] else cv2.INTER_LINEAR  # as SceneImages.resized
        return cv2.resize(a, res, interpolation=interp)

    base = SceneImages.from_arrays(shrink(scene.look_photo(0)), shrink(scene.mask()), shrink(scene.look_reflection(0)))
    looks = [base]
    for i in range(1, n):
        photo, refl = shrink(scene.look_photo(i)), shrink(scene.look_reflection(i))
        for a, what in ((photo, "photo"), (refl, "reflection")):
            if a.shape != base.photo.shape or a.dtype != np.uint8:
                raise InputError(f"scene {scene.root}: look {i}'s {what} is {a.shape[1]}x{a.shape[0]}, "
                                 f"the photo {base.photo.shape[1]}x{base.photo.shape[0]}")
        looks.append(SceneImages(photo=np.ascontiguousarray(photo), mask=base.mask, reflection=np.ascontiguousarray(refl),
                                 march=base.march, footings=base.footings))
    return looks


def render_timelapse(scene: Scene | str | Path, out: str | Path, settings: TimelapseVideoSettings = TimelapseVideoSettings(),
                     *, progress: bool = False, notify: Callable[[str], None] | None = None) -> Path:
    """Render the scene's time-lapse loop (.mp4, .webm, .gif, .webp) atomically -> the path."""
    settings.validate()
    scene = as_scene(scene)
    out = Path(out)
    if out.suffix.lower() not in VIDEO_FORMATS:
        raise InputError(f"output {out}: use {', '.join(VIDEO_FORMATS)}")
    sets = scene.params()
    n = len(sets)
    if n < 2:
        raise InputError(f"scene {scene.root} has {n} parameter set(s): a time-lapse needs at least 2 looks")
    size = tuple(settings.size) if settings.size else default_size(scene.size)
    if out.suffix.lower() in (".mp4", ".webm") and (size[0] % 2 or size[1] % 2):
        size = (size[0] - size[0] % 2, size[1] - size[1] % 2)
        if notify:
            notify(f"note: {out.suffix} needs even sides; rendering {size[0]}x{size[1]}")
    window = fit_window(scene.size, size)
    # every look's images at the output's resolution, once; the mask (and so the march map) is shared
    looks = _looks_for_output(scene, n, size, window)
    base = looks[0]
    total = n * settings.seconds_per_look
    times = loop_times(total, settings.fps)
    rs = RenderSettings(grid=settings.grid, seed=settings.seed, loop_seconds=total, march_steps=settings.march_steps)
    geometry = sets[0]
    colour_names = [k for k in geometry.to_dict() if k.startswith(("oc_", "sh"))]

    for look in looks:  # each look's resampled photo, cached before frames render side by side
        _backdrop(look, window, size[0], size[1])

    def frame(k: int) -> np.ndarray:
        t = float(times[k])
        i, j, w = look_weights(t, n, settings.seconds_per_look, settings.hold)
        a, b = looks[i], looks[j]
        if w <= 0.0 or w >= 1.0:  # a held look: its own images, whose resampled photo is cached
            imgs = a if w <= 0.0 else b
        else:
            imgs = SceneImages(photo=_blend(a.photo, b.photo, w), mask=base.mask,
                               reflection=_blend(a.reflection, b.reflection, w), march=base.march,
                               footings=base.footings)
        pi, pj = sets[i], sets[j]
        p = geometry.replace(**{k: (1.0 - w) * getattr(pi, k) + w * getattr(pj, k) for k in colour_names})
        return render_frame(imgs, p, t, size=size, window=window, settings=rs)

    def frames():
        yield from parallel_frames(frame, len(times))

    bar = None
    if progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=len(times), unit="frame", desc=f"render {out.name}", file=sys.stderr)
    t0 = time.perf_counter()
    try:
        write_video(out, frames(), size=size, fps=settings.fps, n_frames=len(times),
                    progress=(lambda _i: bar.update(1)) if bar else None)
    finally:
        if bar:
            bar.close()
    if notify:
        notify(f"  wrote {out} ({size[0]}x{size[1]}, {len(times)} frames, {time.perf_counter() - t0:.1f} s)")
    return out
