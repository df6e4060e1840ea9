"""`stillwave.animate`: photo -> scene -> segment -> reflect -> fit -> render (-> viewer), in one call.

    import stillwave
    out = stillwave.animate("lake.jpg", "lake/", stillwave.AnimateSettings(budget_seconds=30))

Each stage is the same function a caller can run alone (stillwave.segment.segment_scene, ...);
this runs them in order on one scene folder and times them. With ``resume`` every stage whose
output is already complete is skipped (an interrupted fit continues from its saved best); with
``force`` an existing folder's stage outputs are cleared first. Every stage writes atomically, so
an interrupted run leaves only complete files behind. A run that is refused (a StillwaveError
other than an interruption) removes the folder when it created it.
"""

from __future__ import annotations

import dataclasses

import importlib.resources
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ._guard import run_guard
from .errors import InputError
from .masks import check_water
from .scene import (FIT_BEST_FILE, FIT_STATE_FILE, MASK_FILE, REFLECTION_FILE, SCENE_FILE, SUMMARY_FILES, VIDEO_FILE,
                    VIEWER_FILE, Scene, create_scene)

__all__ = ["AnimateSettings", "AnimateOutput", "animate", "example_photo", "EXAMPLE", "STAGES"]

#: The bundled example photo (a calm lake at night, LGPL-3).
EXAMPLE = "lake.jpg"
#: The stages, in order, as the timings name them.
STAGES = ("scene", "segment", "reflect", "fit", "render", "view")


def example_photo() -> Path:
    """The path of the bundled example photo."""
    p = importlib.resources.files("stillwave") / "examples" / EXAMPLE
    with importlib.resources.as_file(p) as f:
        return Path(f)


@dataclass(frozen=True)
class AnimateSettings:
    """The run's settings (the defaults are `stillwave animate`'s); each stage's other settings
    are its own defaults."""

    mask: str | Path | None = None
    """the user's own water mask (white = water) instead of the network's"""
    seed: int = 0
    """seed of the search and the waves"""
    budget_seconds: float = 60.0
    """time for the parameter search"""
    max_evals: int | None = None
    """also stop the search after this many evaluations (reproducible runs)"""
    size: tuple[int, int] | None = None
    """video size (default: the photo's, longest side at most 1920)"""
    seconds: float = 8.0
    """loop length"""
    fps: float = 30.0
    """frames per second"""
    sets: tuple[str, ...] = ()
    """NAME=VALUE edits of the fitted parameters before rendering"""
    balls: tuple = ()
    """beach balls (render.balls.Ball) on the water of the loop and the viewer, stored in scene.json"""
    viewer: bool = True
    """also write viewer.html"""
    resume: bool = False
    """continue an earlier run in the folder, skipping completed stages"""
    force: bool = False
    """start over in an existing folder"""


@dataclass(frozen=True)
class AnimateOutput:
    """What animate wrote, and how long each stage took."""

    out: Path
    scene: Scene
    seconds: float
    stages: dict[str, float] = field(default_factory=dict)
    """seconds per stage that ran (or was kept)"""
    files: tuple[str, ...] = ()
    """the files in the folder, scene.json first"""

    def summary(self) -> dict:
        """The one JSON line `stillwave animate` prints."""
        fit = self.scene.fit
        return {"out": str(self.out), "seconds": round(self.seconds, 2),
                "stages": {k: round(v, 2) for k, v in self.stages.items()},
                "energy": fit.get("energy"), "water_fraction": self.scene.water_fraction}


def _store_balls(scene: Scene, balls, params) -> None:
    """Check that every ball is on the water (InputError) and store them in scene.json."""
    from .render.balls import check_balls_on_water
    from .render.camera import Camera

    check_balls_on_water(balls, scene.mask(), Camera.from_params(params, scene.size[0] / scene.size[1]))
    scene.set_balls(balls)


def _newer(out: Path, *inputs: Path) -> bool:
    """Whether ``out`` exists and was written after every one of ``inputs`` that exists (what
    `--resume` asks of a stage's output before keeping it, as make does)."""
    if not out.is_file():
        return False
    t = out.stat().st_mtime_ns
    return all(t >= f.stat().st_mtime_ns for f in inputs if f.is_file())


def _video_ok(path: Path, n_frames: int, size: tuple[int, int] | None) -> bool:
    """A complete loop: it opens, has the expected number of frames and size."""
    if not path.is_file() or path.stat().st_size == 0:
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


def animate(photo: str | Path, out: str | Path, settings: AnimateSettings = AnimateSettings(), *,
            progress: Callable[[str], None] | None = None) -> AnimateOutput:
    """Run every stage on ``photo`` into the scene folder ``out``.

    ``progress``: called with a line per stage (and the stages' own notes); progress bars (tqdm,
    stderr) are shown when it is given. Raises InputError / NoWaterError (nothing left behind in a
    folder this call created) or Interrupted (Ctrl-C: the finished stages are kept; rerun with
    ``resume=True``)."""
    from .params import Params, parse_set_args
    from .render.video import default_size, loop_times

    s = settings
    say = progress or (lambda _m: None)
    photo, out = Path(photo), Path(out)
    if s.force and s.resume:
        raise InputError("--force and --resume are exclusive")
    if s.mask and not Path(s.mask).is_file():
        raise InputError(f"mask not found: {s.mask}")
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (s.force or s.resume):
        raise InputError(f"{out} is not empty; pass --resume to continue the run there or --force to start over")
    if not s.budget_seconds > 0:
        raise InputError("--budget-seconds must be positive")
    from .render.video import check_rate  # lazily: the renderer pulls numba
    check_rate(s.seconds, s.fps)
    if s.size is not None:
        from .render.video import parse_size

        parse_size(f"{s.size[0]}x{s.size[1]}")  # the same bounds as --size
    parse_set_args(list(s.sets), Params())  # a misspelt --set is refused now, not after the fit
    from .fit import FitSettings

    fit_settings = FitSettings(budget_seconds=s.budget_seconds, seed=s.seed, max_evals=s.max_evals)
    fit_settings.validate()  # the fit's own checks (--max-evals 0 is refused as by fit and timelapse)
    stages = [st for st in STAGES if st != "view" or s.viewer]
    times: dict[str, float] = {}

    def banner(name: str, what: str) -> None:
        say(f"[{stages.index(name) + 1}/{len(stages)}] {name}: {what}")

    t_all = time.perf_counter()
    with run_guard(out, interrupted=f"interrupted; finished stages are kept in {out}; rerun with --resume to continue") \
            as guard:
        # 1. the scene folder
        banner("scene", str(photo))
        t = time.perf_counter()
        # `--resume` keeps a stage's output only when it is newer than what it was made from (as
        # make does): after `stillwave segment DIR --water X,Y`, the texture, fit and video are redone
        redo = False
        if s.resume and Scene.is_scene(out):
            scene = Scene.open(out)
            if not scene.holds_photo(photo):
                raise InputError(f"--resume: {out} holds the scene of another photo ({scene.meta['photo'].get('source')}); "
                                 "give that photo, or --force to start over with this one")
            say("  kept the existing scene")
        else:
            scene = create_scene(photo, out, force=True)  # --force: the old scene's outputs go with it
        times["scene"] = time.perf_counter() - t
        size = tuple(s.size) if s.size else default_size(scene.size)
        n_frames = len(loop_times(s.seconds, s.fps))

        # 2. water mask
        banner("segment", "finding the water" if not s.mask else f"your mask {s.mask}")
        t = time.perf_counter()
        if s.resume and scene.has("mask") and not s.mask:
            say("  kept mask.png")
        else:
            from .segment import segment_scene

            segment_scene(scene, mask=s.mask, progress=say)
            redo = True
        times["segment"] = time.perf_counter() - t
        scene = Scene.open(out)
        check_water(scene.mask(), what="your mask" if s.mask else "the photo", hint="" if s.mask else None)
        if s.balls:  # a ball off the water is refused now, not after the fit
            from .render.balls import check_balls_on_water

            check_balls_on_water(s.balls, scene.mask())
        guard.keep()  # from here on a late refusal keeps the finished stages for --resume

        # 3. reflection texture
        banner("reflect", "predicting the reflection texture")
        t = time.perf_counter()
        if s.resume and not redo and scene.has("reflection") and _newer(scene.file(REFLECTION_FILE),
                                                                          scene.file(MASK_FILE)):
            say("  kept reflection.png")
        else:
            from .reflect import reflect_scene

            redo = True
            r = reflect_scene(scene)
            say(f"  wrote {r.reflection} ({r.size[0]}x{r.size[1]}, {r.seconds:.1f} s)")
        times["reflect"] = time.perf_counter() - t
        scene = Scene.open(out)

        # 4. parameters
        banner("fit", f"estimating the parameters ({s.budget_seconds:g} s)")
        t = time.perf_counter()
        if s.resume and not redo and scene.fit_done() and _newer(scene.file(FIT_BEST_FILE), scene.file(MASK_FILE),
                                                                  scene.file(REFLECTION_FILE)):
            say("  kept the fitted parameters")
        else:
            from .fit import FitInterrupted, fit_scene

            stale = s.resume and redo
            redo = True

            try:
                fit_scene(scene, dataclasses.replace(fit_settings, resume=s.resume and not stale
                                                     and scene.file(FIT_STATE_FILE).is_file()))
            except FitInterrupted:
                raise KeyboardInterrupt from None
        times["fit"] = time.perf_counter() - t
        scene = Scene.open(out)

        # 5. the loop
        from .render import VideoSettings, render_video
        from .render.output import scene_params

        video = scene.file(VIDEO_FILE)
        banner("render", f"{size[0]}x{size[1]}, {n_frames} frames -> {video}")
        t = time.perf_counter()
        if (s.resume and not redo and not s.sets and not s.balls and _newer(video, scene.file(FIT_BEST_FILE))
                and _video_ok(video, n_frames, size)):
            say("  kept loop.mp4")
        else:
            if not scene.params():
                say("note: no fitted parameters in the scene (run `stillwave fit`); using the defaults")
            params = parse_set_args(list(s.sets), scene_params(scene, 0))
            if s.balls:
                _store_balls(scene, s.balls, params)
            render_video(scene, video, VideoSettings(size=size, seconds=s.seconds, fps=s.fps, seed=s.seed),
                         params=params, progress=progress is not None, notify=say)
        times["render"] = time.perf_counter() - t

        # 6. the viewer
        if s.viewer:
            from .viewer import build_viewer

            banner("view", f"writing {scene.file(VIEWER_FILE)}")
            t = time.perf_counter()
            build_viewer(scene, scene.file(VIEWER_FILE))
            times["view"] = time.perf_counter() - t

    scene = Scene.open(out)
    files = tuple(f for f in (SCENE_FILE, scene.path("photo").name, *SUMMARY_FILES) if scene.file(f).is_file())
    return AnimateOutput(out=out, scene=scene, seconds=time.perf_counter() - t_all, stages=times, files=files)
