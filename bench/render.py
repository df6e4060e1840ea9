"""Benchmark of the offline renderer (issue: the package and the offline renderer).

    python -m bench.render            # prints one JSON object as its last line

search_frames_per_s (the headline): candidates per second through the search's real
  path, fit.energy.Energy.render_solved (shading components, least-squares colour solve, shaded
  frame) at the search phase's real size and grid: VARIANTS["cheap"] (128x128, FFT grid 128),
  in batches of the default optimiser's population (DE, 20). search_frames_per_s_final: the same
  for the refinement that ends the search (VARIANTS["full-bf16"]: 256x256, grid 128, JADE's 12).
  Both with the scene images Energy itself derives (fit.energy._fit_resolution) from a 768x480
  photo. render_batch_frames_per_s_256: render_batch with given
  colours at 256x256, 64 per call, which the search never runs; also at grid 256 and with the
  images at 768x480. bench_scene says which scene each figure used (the shared photo
  plasma-summer_1am.jpg, or a synthetic fallback where ../shared is absent).
video_frame_s_1080p: seconds per 1920x1080 frame at the video's settings (grid 512) (<= 0.25).
video_frame_s_1080p_4balls: the same with four beach balls on the water (render.balls; issue 17:
  <= 1.3 x the figure without), timed interleaved with plain frames
  (video_frame_s_1080p_plain_interleaved) so that both see the same machine load.
peak_rss_mb_4032x3024: peak memory of a process rendering one 4032x3024 frame (<= 2000).
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import numpy as np

from bench._common import SHARED, emit, machine, peak_rss_mb, timed


def _scene(width: int, height: int):
    import cv2

    from stillwave.io import load_photo
    from stillwave.render import SceneImages
    from stillwave.render.textures import mirror_texture

    src = SHARED / "photos" / "plasma-summer_1am.jpg"
    if src.is_file():
        photo = cv2.resize(load_photo(src), (width, height), interpolation=cv2.INTER_AREA)
        shore = 0.667
    else:  # CI without ../shared: a synthetic frame of the same size
        y = np.linspace(0, 1, height)[:, None, None]
        photo = np.broadcast_to((np.array([70, 110, 200]) * (1 - y) + np.array([230, 200, 210]) * y), (height, width, 3)).astype(np.uint8)
        shore = 0.6
    mask = np.zeros((height, width), np.uint8)
    mask[int(height * shore) :] = 255
    return SceneImages.from_arrays(photo, mask, mirror_texture(photo, mask)), shore


def _scene_name() -> str:
    src = SHARED / "photos" / "plasma-summer_1am.jpg"
    return f"photo {src.name}" if src.is_file() else "synthetic fallback (../shared/photos absent)"


def bench_search(batch: int = 64) -> dict:
    from stillwave.fit.energy import VARIANTS, Energy, _fit_resolution
    from stillwave.fit.settings import FitSettings
    from stillwave.fit.optimizers import make_optimizer
    from stillwave.params import Params
    from stillwave.render import RenderSettings, render_batch

    photo_images, shore = _scene(768, 480)
    window = (0.0, shore, 1.0, 1.0)
    rng = np.random.default_rng(0)
    ps = [Params.from_unit(rng.random(22)) for _ in range(batch)]
    scene = _scene_name()
    out = {"bench_scene": {"search": f"{scene}, resized to 768x480, water below {shore:g} of the height"}}
    # the search's real path: Energy.render_solved at each phase's variant and population
    pop = getattr(make_optimizer("de"), "popsize", 20)
    phases = (("", "cheap", pop), ("_final", FitSettings().refine, FitSettings().refine_pop))
    for key, name, n in phases:
        v = VARIANTS[name]
        e = Energy(photo_images, name, window=window)
        r = timed(lambda: e.render_solved(ps[:n]), warmup=1, runs=7)
        out[f"search_frames_per_s{key}"] = n / r["median_s"]
        out[f"search_frames_per_s{key}_cpu_time_2_cores"] = 2 * n / r["median_cpu_s"]
        out[f"search_ms_per_frame{key}"] = 1e3 * r["median_s"] / n
        out[f"search_timing{key}"] = r
        out[f"search_settings{key}"] = {"variant": name, "size": v.size, "grid": v.grid, "march_steps": v.march_steps,
                                        "batch": n, "path": "Energy.render_solved (components + colour solve + shade)",
                                        "images": list(e.images.size) if hasattr(e, "images") else None}
    # render_batch with given colours at 256x256 (not what the search runs)
    v = VARIANTS["full"]
    search_images = _fit_resolution(photo_images, window, v.size)
    out["render_batch_settings"] = {"grid": v.grid, "march_steps": v.march_steps, "images": list(search_images.size),
                                    "size": [256, 256], "batch": batch}
    for key, grid, images in (("", v.grid, search_images), ("_grid256", 256, search_images), ("_768x480", v.grid, photo_images)):
        st = RenderSettings(grid=grid, march_steps=v.march_steps)
        r = timed(lambda: render_batch(images, ps, 0.5, size=(256, 256), window=window, settings=st), warmup=1, runs=7)
        out[f"render_batch_frames_per_s_256{key}"] = batch / r["median_s"]
        out[f"render_batch_frames_per_s_256{key}_cpu_time_2_cores"] = 2 * batch / r["median_cpu_s"]
        out[f"render_batch_timing_256{key}"] = r
    return out


def bench_video() -> dict:
    from stillwave.params import Params
    from stillwave.render import RenderSettings, render_frame

    images, _ = _scene(1920, 1080)
    _BENCH_SCENES["video"] = f"{_scene_name()}, resized to 1920x1080"
    p = Params(windspeed=6.0, height=5.0, angle=88.0, fov=50.0, patch_size=256.0)
    st = RenderSettings(grid=512)
    ts = iter(np.linspace(0, 7.9, 100))
    r = timed(lambda: render_frame(images, p, float(next(ts)), size=(1920, 1080), settings=st), warmup=1, runs=5)
    return {"video_frame_s_1080p": r["median_s"], "video_frame_cpu_s_1080p": r["median_cpu_s"], "video_timing": r}


_BENCH_SCENES: dict = {}

#: Four beach balls on the bench scene's water (photo coordinates; radius m; colour).
BENCH_BALLS = ((0.3, 0.8, 0.6, "#e8312a"), (0.55, 0.75, 0.5, "#ffcc00"), (0.7, 0.9, 0.8, "#2050ff"), (0.45, 0.95, 0.7, "#20c040"))


def bench_video_balls() -> dict:
    """video_frame_s_1080p with 4 balls (target <= 1.3 x the figure without), measured
    interleaved with the plain frame (the same warm-up, the same runs), so both see the same load."""
    from stillwave.params import Params
    from stillwave.render import Ball, RenderSettings, render_frame

    images, _ = _scene(1920, 1080)
    p = Params(windspeed=6.0, height=5.0, angle=88.0, fov=50.0, patch_size=256.0)
    st = RenderSettings(grid=512)
    balls = [Ball(*b) for b in BENCH_BALLS]
    ts = iter(np.linspace(0, 7.9, 100))
    plain, with_balls = [], []
    import time

    for k in range(6):  # the first of each is the warm-up
        for out, bb in ((plain, ()), (with_balls, balls)):
            t = float(next(ts))
            t0 = time.perf_counter()
            render_frame(images, p, t, size=(1920, 1080), settings=st, balls=bb)
            if k:
                out.append(time.perf_counter() - t0)
    a, b = float(np.median(plain)), float(np.median(with_balls))
    return {"video_frame_s_1080p_plain_interleaved": a, "video_frame_s_1080p_4balls": b,
            "video_4balls_ratio": b / a, "video_4balls_runs_s": with_balls, "video_plain_runs_s": plain}


def child_4k() -> None:
    from stillwave.params import Params
    from stillwave.render import RenderSettings, render_frame

    images, _ = _scene(4032, 3024)
    img = render_frame(images, Params(), 1.0, settings=RenderSettings(grid=512))
    assert img.shape == (3024, 4032, 3)
    print(peak_rss_mb())


def bench_memory() -> dict:
    out = subprocess.run([sys.executable, "-m", "bench.render", "--child-4k"], capture_output=True, text=True, check=True)
    return {"peak_rss_mb_4032x3024": float(out.stdout.strip().splitlines()[-1])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--child-4k", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child_4k:
        child_4k()
        return
    res = {"bench": "render", "machine": machine()}
    res.update(bench_search())
    res.update(bench_video())
    res.update(bench_video_balls())
    res.update(bench_memory())
    res["bench_scene"].update(_BENCH_SCENES, video_4balls=f"{_scene_name()}, resized to 1920x1080",
                              memory=f"{_scene_name()}, resized to 4032x3024")
    res["load_avg_at_end"] = __import__("os").getloadavg()
    res["targets"] = {"search_frames_per_s": ">= 150 (set when the figure was render_batch at 256x256)", "video_frame_s_1080p": "<= 0.25",
                      "video_frame_s_1080p_4balls": "<= 1.3 x video_frame_s_1080p", "peak_rss_mb_4032x3024": "<= 2000"}
    emit(res, "render")


if __name__ == "__main__":
    main()
