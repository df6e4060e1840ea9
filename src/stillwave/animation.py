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
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ._guard import check_out, run_guard, scene_for_photo
from .errors import InputError
from .fit.settings import DEFAULT_BUDGET_SECONDS
from .options import setting
from .render.settings import parse_size
from .masks import check_water
from .scene import FIT_BEST_FILE, FIT_STATE_FILE, SCENE_FILE, SUMMARY_FILES, VIDEO_FILE, VIEWER_FILE, Scene

__all__ = ["AnimateSettings", "AnimateOutput", "animate", "example_photo", "EXAMPLE", "STAGES", "BANNER", "BANNER_RE"]

#: The bundled example photo (a calm lake at night, LGPL-3).
EXAMPLE = "lake.jpg"
#: The stages, in order, as the timings name them.
STAGES = ("scene", "segment", "reflect", "fit", "render", "view")
#: A stage's line in animate's progress, "[2/6] segment: finding the water": BANNER's fields are
#: the stage's number, the count, its name and what it does; BANNER_RE reads them back (the
#: batch's stage times and the studio's stage table do).
BANNER = "[{index}/{count}] {name}: {what}"
BANNER_RE = re.compile(r"^\[(\d+)/(\d+)\] (\w+): (.*)$")


def example_photo() -> Path:
    """The path of the bundled example photo."""
    p = importlib.resources.files("stillwave") / "examples" / EXAMPLE
    with importlib.resources.as_file(p) as f:
        return Path(f)


def _parse_balls(texts) -> tuple:
    from .render.balls import parse_ball

    return tuple(parse_ball(t) for t in texts)


@dataclass(frozen=True)
class AnimateSettings:
    """The run's settings (the defaults are `stillwave animate`'s and define its options); each
    stage's other settings are its own defaults. Checked by :func:`animate` when it starts."""

    mask: str | Path | None = setting(None, metavar="FILE")
    """your own water mask (white = water) instead of the network's"""
    seed: int = 0
    """seed of the search and the waves"""
    budget_seconds: float = DEFAULT_BUDGET_SECONDS
    """time for the parameter search"""
    max_evals: int | None = None
    """also stop the search after this many evaluations (reproducible runs)"""
    size: tuple[int, int] | None = setting(None, parse=parse_size, metavar="WxH")
    """video size (default: the photo's, longest side at most 1920)"""
    seconds: float = 8.0
    """loop length"""
    fps: float = 30.0
    """frames per second (at most 120)"""
    sets: tuple[str, ...] = setting((), flag="--set", repeat=True, metavar="NAME=VALUE")
    """edit a fitted parameter before rendering (repeatable)"""
    balls: tuple = setting((), flag="--ball", repeat=True, parse=_parse_balls, metavar="U,V[,RADIUS[,COLOUR]]")
    """a beach ball floating on the water at photo point U,V (0..1, on the water), RADIUS metres
    (default 0.5), COLOUR #rrggbb or a name (default #e8312a); repeatable; stored in scene.json"""
    viewer: bool = setting(True, flag="--no-viewer")
    """write viewer.html"""
    resume: bool = False
    """continue an earlier run in OUT, skipping completed stages"""
    force: bool = False
    """start over in an existing OUT"""

    def fit_settings(self):
        """The fit's settings of the run (stillwave.fit.FitSettings, validated)."""
        from .fit import FitSettings

        return FitSettings(budget_seconds=self.budget_seconds, seed=self.seed, max_evals=self.max_evals)

    def validate(self) -> None:
        """InputError for what a run with these settings refuses whatever the photo (called by
        animate when it starts, and by a batch once for all its photos)."""
        from .params import Params, parse_set_args
        from .render.settings import check_rate

        if not self.budget_seconds > 0:
            raise InputError("--budget-seconds must be positive")
        check_rate(self.seconds, self.fps)
        if self.size is not None:
            parse_size(f"{self.size[0]}x{self.size[1]}")  # the same bounds as --size
        parse_set_args(list(self.sets), Params())  # a misspelt --set is refused now, not after the fit
        self.fit_settings()  # the fit's own checks (--max-evals 0 is refused as by fit and timelapse)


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


@dataclass(frozen=True)
class _Step:
    """One stage of the run: what it does (the banner), whether its output is current (kept by
    --resume), what it keeps, and how it runs."""

    name: str
    what: str
    current: Callable[[], bool]
    kept: str
    run: Callable[[], None]


def animate(photo: str | Path, out: str | Path, settings: AnimateSettings = AnimateSettings(), *,
            progress: Callable[[str], None] | None = None) -> AnimateOutput:
    """Run every stage on ``photo`` into the scene folder ``out``.

    ``progress``: called with a line per stage (and the stages' own notes); progress bars (tqdm,
    stderr) are shown when it is given. Raises InputError / NoWaterError (nothing left behind in a
    folder this call created) or Interrupted (Ctrl-C: the finished stages are kept; rerun with
    ``resume=True``)."""
    from .params import parse_set_args
    from .render.video import default_size, loop_times

    s = settings
    say = progress or (lambda _m: None)
    photo, out = Path(photo), Path(out)
    check_out(out, force=s.force, resume=s.resume, mask=s.mask)
    s.validate()
    fit_settings = s.fit_settings()
    stages = [st for st in STAGES if st != "view" or s.viewer]
    times: dict[str, float] = {}

    def banner(name: str, what: str) -> None:
        say(BANNER.format(index=stages.index(name) + 1, count=len(stages), name=name, what=what))

    t_all = time.perf_counter()
    with run_guard(out, interrupted=f"interrupted; finished stages are kept in {out}; rerun with --resume to continue") \
            as guard:
        if guard.lock.took_over is not None:
            say(f"  took over the lock of {out} left by a run that was stopped (pid {guard.lock.took_over.get('pid', '?')})")
        banner("scene", str(photo))
        t = time.perf_counter()
        scene = scene_for_photo(photo, out, resume=s.resume, say=say)
        times["scene"] = time.perf_counter() - t
        size = tuple(s.size) if s.size else default_size(scene.size)
        n_frames = len(loop_times(s.seconds, s.fps))

        banner("segment", "finding the water" if not s.mask else f"your mask {s.mask}")
        t = time.perf_counter()
        # `--resume` keeps a stage's output only when it is newer than what it was made from (as
        # make does): after `stillwave segment DIR --water X,Y`, the texture, fit and video are redone
        redo = not (s.resume and scene.has("mask") and not s.mask)
        if redo:
            from .segment import segment_scene

            segment_scene(scene, mask=s.mask, progress=say)
        else:
            say("  kept mask.png")
        times["segment"] = time.perf_counter() - t
        scene = Scene.open(out)
        check_water(scene.mask(), what="your mask" if s.mask else "the photo", hint="" if s.mask else None)
        if s.balls:  # a ball off the water is refused now, not after the fit
            from .render.balls import check_balls_on_water

            check_balls_on_water(s.balls, scene.mask())
        guard.keep()  # from here on a late refusal keeps the finished stages for --resume

        def reflect() -> None:
            from .reflect import reflect_scene

            r = reflect_scene(scene)
            say(f"  wrote {r.reflection} ({r.size[0]}x{r.size[1]}, {r.seconds:.1f} s)")

        def fit() -> None:
            from .fit import FitInterrupted, fit_scene

            # a fit interrupted before an earlier stage was redone does not continue
            resume = s.resume and not redo and scene.file(FIT_STATE_FILE).is_file()
            try:
                fit_scene(scene, dataclasses.replace(fit_settings, resume=resume))
            except FitInterrupted:
                raise KeyboardInterrupt from None

        def render() -> None:
            from .render import VideoSettings, render_video
            from .render.output import scene_params

            if not scene.params():
                say("note: no fitted parameters in the scene (run `stillwave fit`); using the defaults")
            params = parse_set_args(list(s.sets), scene_params(scene, 0))
            if s.balls:
                _store_balls(scene, s.balls, params)
            render_video(scene, video, VideoSettings(size=size, seconds=s.seconds, fps=s.fps, seed=s.seed),
                         params=params, progress=progress is not None, notify=say)

        def video_current() -> bool:
            from . import render

            return not s.sets and not s.balls and render.video_is_current(video, n_frames, size, scene.file(FIT_BEST_FILE))

        def view() -> None:
            from .viewer import build_viewer

            build_viewer(scene, scene.file(VIEWER_FILE))

        from .fit.stage import fit_is_current
        from .reflect.stage import reflection_is_current

        video = scene.file(VIDEO_FILE)
        steps = [_Step("reflect", "predicting the reflection texture", lambda: reflection_is_current(scene),
                       "reflection.png", reflect),
                 _Step("fit", f"estimating the parameters ({s.budget_seconds:g} s)", lambda: fit_is_current(scene),
                       "the fitted parameters", fit),
                 _Step("render", f"{size[0]}x{size[1]}, {n_frames} frames -> {video}", video_current, "loop.mp4", render)]
        if s.viewer:
            steps.append(_Step("view", f"writing {scene.file(VIEWER_FILE)}", lambda: False, "", view))
        for step in steps:
            banner(step.name, step.what)
            t = time.perf_counter()
            if s.resume and not redo and step.current():
                say(f"  kept {step.kept}")
            else:
                step.run()
                redo = True
            times[step.name] = time.perf_counter() - t
            scene = Scene.open(out)

    scene = Scene.open(out)
    files = tuple(f for f in (SCENE_FILE, scene.path("photo").name, *SUMMARY_FILES) if scene.file(f).is_file())
    return AnimateOutput(out=out, scene=scene, seconds=time.perf_counter() - t_all, stages=times, files=files)
