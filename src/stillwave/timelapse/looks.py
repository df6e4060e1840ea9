"""`stillwave.timelapse.timelapse`: one photo -> recoloured looks -> one scene with a parameter set per look.

    from stillwave.timelapse import timelapse, TimelapseSettings
    out = timelapse("lake.jpg", "lake_tl", TimelapseSettings(presets=("dusk", "night")))

Paper §6 (Fig. 9b): recolour the photo (timelapse.transfer), estimate a reflection texture and
the parameters for each recoloured photo, take the **median** of the wave and camera parameters
over all looks (so the geometry does not jitter) and interpolate textures, water colour and
light over time. Here, through the stage API:

1. ``create_scene`` + ``segment_scene`` once: the water mask is the same for every look;
2. per look i >= 1 a working scene ``looks/look_i`` (Scene.look_dir) holds the recoloured photo
   and the shared mask; ``reflect_scene`` and ``fit_scene`` run on it (look 0 is the scene);
3. the median geometry (:data:`GEOMETRY_NAMES`) is given to every look, and each look's water
   colour and SH light are solved again for it (the fit's own least-squares colour solve,
   fit.colors, on the look's photo and texture): the colours then match the geometry they are
   shown with;
4. Scene.set_look / Scene.set_timelapse write the per-look photos and textures, scene.json's list
   of sets and the demo-format list (timelapse.json); timelapse.video renders the cross-faded
   loop (timelapse.mp4) and viewer.build the page with its time-lapse slider.

With ``resume`` every look whose fit is complete is kept; ``force`` starts over.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .._guard import check_out, run_guard, scene_for_photo
from ..errors import InputError
from ..options import setting
from ..params import PARAM_SPECS, Params
from ..render.settings import parse_size
from .transfer import TRANSFER_METHODS

__all__ = ["TimelapseSettings", "TimelapseOutput", "Look", "timelapse", "median_geometry", "GEOMETRY_NAMES",
           "MAX_LOOKS", "MIN_LOOKS", "TEXTURE_MODES"]

#: The parameters that are the same in every look (their median): waves and camera.
GEOMETRY_NAMES: tuple[str, ...] = tuple(s.name for s in PARAM_SPECS if s.group in ("waves", "camera"))
#: Looks per time-lapse, the photo's own included. Each look costs a fit of budget_seconds and a
#: photo and texture in the viewer's page (about 2 x 1 MB at 1080p): 12 is an hour-long 4K
#: viewer's worth already; a longer sequence is several time-lapses.
MAX_LOOKS = 12
MIN_LOOKS = 2
#: How each look gets its reflection texture (TimelapseSettings.textures).
TEXTURE_MODES = ("map", "network")
#: Size of the colour re-solve's renders (the fit's search size).
_SOLVE_SIZE = 256
_SOLVE_TIMES = (0.0, 1.3, 2.7, 4.1)


@dataclass(frozen=True)
class TimelapseSettings:
    """The run's settings (the defaults are `stillwave timelapse`'s)."""

    refs: tuple[str | Path, ...] = setting((), flag="--ref", repeat=True, metavar="IMAGE")
    """a look: the photo recoloured after this image's colours (any size; repeatable)"""
    presets: tuple[str, ...] = setting((), flag="--preset", repeat=True, metavar="NAME")
    """a built-in look (listed at the end of --help; repeatable)"""
    transfer: str = setting("regions", choices=TRANSFER_METHODS)
    """colour transfer for --ref looks: regions (sky, land and water each after the reference's own)
    or linear (one map for the whole photo); both POT's Gaussian optimal-transport map"""
    seconds_per_look: float = 4.0
    """video seconds per look (hold + cross-fade to the next)"""
    hold: float = 1.0
    """seconds a look is shown before fading to the next"""
    size: tuple[int, int] | None = setting(None, parse=parse_size, metavar="WxH")
    """video size (default: the photo's, longest side at most 1920)"""
    fps: float = 30.0
    """frames per second (at most 120)"""
    budget_seconds: float = 30.0
    """parameter search time per look"""
    max_evals: int | None = None
    """also stop each search after this many evaluations (reproducible runs)"""
    seed: int = 0
    """seed of the searches, the transfer's samples and the waves"""
    textures: str = setting("map", choices=TEXTURE_MODES)
    """each look's reflection texture: map (the photo's texture through the look's colour map, one
    network run, the same reflections in every look) or network (the network on each look's
    recoloured photo, as the paper; one run per look)"""
    mask: str | Path | None = setting(None, metavar="FILE")
    """your own water mask (white = water) instead of the network's"""
    video: bool = setting(True, flag="--no-video")
    """render timelapse.mp4"""
    viewer: bool = setting(True, flag="--no-viewer")
    """write viewer.html"""
    segment_max_edge: int | None = setting(None, experimental=True)
    """segmentation's finest level (default: segment's own); smaller is faster"""
    reflect_work_size: int | None = setting(None, experimental=True)
    """reflection network's working size (default: reflect's own)"""
    resume: bool = False
    """continue an earlier run in OUT, keeping finished looks"""
    force: bool = False
    """start over in an existing OUT"""

    def looks(self) -> list["Look"]:
        from .transfer import resolve_preset

        out: list[Look] = [Look("photo", "photo", None)]  # look 0: the photo itself, as in the paper
        for r in self.refs:
            out.append(Look(Path(r).stem, "ref", str(r)))
        for p in self.presets:
            name, _ = resolve_preset(p)
            out.append(Look(name, "preset", name))
        return out

    def validate(self) -> list["Look"]:
        if self.force and self.resume:
            raise InputError("--force and --resume are exclusive")
        looks = self.looks()  # references first, then presets
        n = len(looks)
        if n < MIN_LOOKS:
            raise InputError(
                "1 look (the photo alone) is no time-lapse: give at least one --ref or --preset, "
                "or use `stillwave animate` for one look")
        if n > MAX_LOOKS:
            raise InputError(
                f"{n} looks: a time-lapse has at most {MAX_LOOKS} (each look is a {self.budget_seconds:g}-s fit and "
                f"a photo and a texture in the viewer); make several time-lapses of fewer looks")
        if self.transfer not in TRANSFER_METHODS:
            raise InputError(f"unknown colour transfer {self.transfer!r}; use one of {', '.join(TRANSFER_METHODS)}")
        if not self.budget_seconds > 0:
            raise InputError("--budget-seconds must be positive")
        from ..render.settings import check_rate
        check_rate(self.seconds_per_look, self.fps, "--seconds-per-look")
        if not 0 <= self.hold < self.seconds_per_look:
            raise InputError(f"--hold must be at least 0 and less than --seconds-per-look ({self.seconds_per_look:g})")
        if self.max_evals is not None and self.max_evals < 1:
            raise InputError("--max-evals must be at least 1")
        if self.textures not in TEXTURE_MODES:
            raise InputError(f"unknown --textures {self.textures!r}; use one of {', '.join(TEXTURE_MODES)}")
        if self.mask and not Path(self.mask).is_file():
            raise InputError(f"mask not found: {self.mask}")
        return looks


@dataclass(frozen=True)
class Look:
    """One look of a time-lapse: its name, what made it ('photo', 'ref', 'preset') and the source."""

    name: str
    kind: str
    source: str | None

    def to_json(self) -> dict:
        return {"name": self.name, "kind": self.kind, "source": self.source}


@dataclass(frozen=True)
class TimelapseOutput:
    out: Path
    scene: "object"
    looks: tuple[Look, ...]
    params: tuple[Params, ...]
    """the sets written: the median geometry, each look's colours"""
    fitted: tuple[Params, ...]
    """each look's own fit, before the median"""
    seconds: float
    stages: dict[str, float] = field(default_factory=dict)
    files: tuple[str, ...] = ()

    def summary(self) -> dict:
        g = {n: round(getattr(self.params[0], n), 4) for n in GEOMETRY_NAMES}
        return {"out": str(self.out), "looks": [lk.name for lk in self.looks], "seconds": round(self.seconds, 2),
                "stages": {k: round(v, 2) for k, v in self.stages.items()}, "geometry": g,
                "water_color": [[round(float(x), 4) for x in p.water_color] for p in self.params]}


def median_geometry(sets: Sequence[Params]) -> dict[str, float]:
    """The median over ``sets`` of each wave and camera parameter (:data:`GEOMETRY_NAMES`).

    The wind direction is axial: the spectrum depends on cos 2(phi - winddir), so 0 and 180
    degrees are the same sea, and the plain median of 2, 90 and 178 (90) would be the one
    direction none of the looks has. Its median is the looks' direction with the least summed
    distance modulo 180 degrees (the sample's axial median)."""
    if not sets:
        raise ValueError("no parameter sets")
    med = {n: float(np.median([getattr(p, n) for p in sets])) for n in GEOMETRY_NAMES}
    if "winddir" in med:
        dirs = np.array([p.winddir for p in sets], float)
        d = (dirs[:, None] - dirs[None, :] + 90.0) % 180.0 - 90.0  # axial differences in [-90, 90)
        med["winddir"] = float(dirs[int(np.argmin(np.abs(d).sum(1)))])
    return med


def resolve_colors(photo: np.ndarray, mask: np.ndarray, reflection: np.ndarray, params: Params) -> Params:
    """``params`` with its water colour and SH light solved for this photo and texture at its
    geometry: fit.colors' least squares over block means, at the fit's search size, pooled over a
    few times of the loop (the wave realisation differs from the photo's anyway)."""
    from ..fit.colors import ColorStats, color_stats_batch, solve_colors
    from ..fit.energy import water_window
    from ..render import RenderSettings, SceneImages, components_array

    images = SceneImages.from_arrays(photo, mask, reflection)
    w, h = images.size
    s = min(1.0, 768 / max(w, h))
    if s < 1.0:
        images = images.resized(max(16, int(w * s)), max(16, int(h * s)))
    window = water_window(images.mask)
    comps = components_array(images, [params] * len(_SOLVE_TIMES), list(_SOLVE_TIMES), size=(_SOLVE_SIZE, _SOLVE_SIZE),
                             window=window, settings=RenderSettings(grid=256))
    target = np.ascontiguousarray(comps[0, ..., -3:])
    stats = color_stats_batch(comps, target)
    pooled = ColorStats(*(np.concatenate([getattr(st, k) for st in stats]) for k in ("tf", "t1f", "fy", "f1y", "target", "weight")))
    return solve_colors(pooled, params)


def timelapse(photo: str | Path, out: str | Path, settings: TimelapseSettings, *,
              progress: Callable[[str], None] | None = None) -> TimelapseOutput:
    """Make the time-lapse of ``photo`` into the scene folder ``out`` (see the module's docstring).

    Raises InputError before anything is written for a bad reference, preset or look count; a
    refused run leaves nothing behind in a folder it created; Interrupted keeps the finished looks
    (rerun with ``resume=True``)."""
    from ..scene import SCENE_FILE, TIMELAPSE_VIDEO_FILE, VIEWER_FILE, Scene
    from .transfer import load_reference

    s = settings
    say = progress or (lambda _m: None)
    photo, out = Path(photo), Path(out)
    looks = s.validate()
    refs = {str(r): load_reference(r) for r in s.refs}  # every reference read (and refused) first
    check_out(out, force=s.force, resume=s.resume, mask=s.mask)
    if s.size is not None:
        from ..render.settings import parse_size

        parse_size(f"{s.size[0]}x{s.size[1]}")
    times: dict[str, float] = {}
    t_all = time.perf_counter()
    with run_guard(out, interrupted=f"interrupted; finished looks are kept in {out}; rerun with --resume to continue") \
            as guard:
        if guard.lock.took_over is not None:
            say(f"  took over the lock of {out} left by a run that was stopped (pid {guard.lock.took_over.get('pid', '?')})")
        scene = _base_scene(photo, out, s, say, times)
        guard.keep()  # the mask is made and checked: a later refusal keeps the folder for --resume
        fitted = _fit_looks(scene, looks, refs, s, say, times)
        scene = Scene.open(out)  # with the looks' photos and textures
        t = time.perf_counter()
        med = median_geometry(fitted)
        sets = []
        for i, p in enumerate(fitted):
            base = p.replace(**med)
            sets.append(resolve_colors(_look_photo(scene, i), scene.mask(), _look_reflection(scene, i), base))
        looks_json = [{**lk.to_json(), "fit": _fit_summary(scene, i), "fitted": fitted[i].to_dict()}
                      for i, lk in enumerate(looks)]
        scene.set_timelapse(looks_json, sets, source="stillwave timelapse")
        times["median"] = time.perf_counter() - t
        say("  median geometry: " + ", ".join(f"{k} {v:.3g}" for k, v in med.items()))
        if s.video:
            from .video import TimelapseVideoSettings, render_timelapse

            t = time.perf_counter()
            video = scene.file(TIMELAPSE_VIDEO_FILE)
            vs = TimelapseVideoSettings(size=s.size, seconds_per_look=s.seconds_per_look, hold=s.hold, fps=s.fps,
                                        seed=s.seed)
            say(f"[render] {len(sets)} looks x {s.seconds_per_look:g} s -> {video}")
            render_timelapse(scene, video, vs, progress=progress is not None, notify=say)
            scene = Scene.open(out)
            scene.set_timelapse_video()
            times["render"] = time.perf_counter() - t
        if s.viewer:
            from ..viewer import build_viewer

            t = time.perf_counter()
            say(f"[view] {scene.file(VIEWER_FILE)}")
            build_viewer(scene, scene.file(VIEWER_FILE))
            times["view"] = time.perf_counter() - t
    scene = Scene.open(out)
    names = [SCENE_FILE, scene.path("photo").name] + sorted(
        v for k, v in scene.meta.get("files", {}).items() if k != "photo" and scene.file(v).is_file())
    if s.viewer:
        names.append(VIEWER_FILE)
    files = tuple(dict.fromkeys(n for n in names if scene.file(n).is_file()))
    return TimelapseOutput(out=out, scene=scene, looks=tuple(looks), params=tuple(sets), fitted=tuple(fitted),
                           seconds=time.perf_counter() - t_all, stages=times, files=files)


def _base_scene(photo: Path, out: Path, s: TimelapseSettings, say, times):
    """The scene folder with the photo and its water mask (look 0's texture comes with its fit)."""
    from ..masks import check_water
    from ..scene import Scene
    from ..segment import SegmentSettings, segment_scene

    t = time.perf_counter()
    say(f"[scene] {photo}")
    scene = scene_for_photo(photo, out, resume=s.resume, say=say)  # a new one: the old looks go too
    times["scene"] = time.perf_counter() - t
    t = time.perf_counter()
    say("[segment] finding the water (once: every look shares the mask)" if not s.mask else f"[segment] your mask {s.mask}")
    if s.resume and scene.has("mask") and not s.mask:
        say("  kept mask.png")
    else:
        seg = SegmentSettings() if s.segment_max_edge is None else SegmentSettings(max_edge=s.segment_max_edge)
        segment_scene(scene, seg, mask=s.mask, progress=say)
    scene = Scene.open(out)
    check_water(scene.mask(), what="your mask" if s.mask else "the photo", hint="" if s.mask else None)
    times["segment"] = time.perf_counter() - t
    return scene


def _colour_map(photo: np.ndarray, mask: np.ndarray, look: Look, refs: dict, s: TimelapseSettings, index: int):
    """Look ``index``'s colour map (a function of an image; None for the photo itself), estimated
    on the scene's ``photo``: it recolours the photo and, with ``textures='map'``, look 0's texture."""
    from .transfer import linear_map, preset_map

    if look.kind == "photo":
        return None
    if look.kind == "ref" and s.transfer == "regions":
        from .regions import region_map

        return region_map(photo, mask, refs[look.source], seed=s.seed + index)
    if look.kind == "ref":
        return linear_map(photo, refs[look.source], method=s.transfer, seed=s.seed + index)
    return preset_map(photo, look.source)


def _look_scene(scene, index: int):
    """Look ``index``'s working scene (look 0: the scene itself)."""
    from ..scene import Scene

    return scene if index == 0 else Scene.open(scene.look_dir(index))


def _look_photo(scene, index: int) -> np.ndarray:
    return scene.look_photo(index)


def _look_reflection(scene, index: int) -> np.ndarray:
    return scene.look_reflection(index)


def _fit_summary(scene, index: int) -> dict:
    fit = _look_scene(scene, index).fit
    return {k: fit[k] for k in ("energy", "evals", "seconds", "optimizer") if k in fit}


def _fit_looks(scene, looks: list[Look], refs: dict, s: TimelapseSettings, say, times) -> list[Params]:
    """Per look: its recoloured photo, reflection texture and fit -> each look's own fitted set."""
    from ..fit import FitInterrupted, FitSettings, fit_scene
    from ..reflect import ReflectSettings, reflect_scene
    from ..scene import Scene

    fitted: list[Params] = []
    mask = scene.mask()
    rs = ReflectSettings() if s.reflect_work_size is None else ReflectSettings(work_size=s.reflect_work_size)
    base: dict[str, np.ndarray] = {}  # look 0's photo and texture, read once for every look's colour map
    for i, look in enumerate(looks):
        say(f"[look {i + 1}/{len(looks)}] {look.name}" + (f" ({look.kind} {look.source})" if look.kind != "photo" else ""))
        t = time.perf_counter()
        made = {}  # this look's photo and texture as written now (set_look needs not read them back)
        if i == 0:
            work = scene
        else:
            d = scene.look_dir(i)
            made_from = scene.meta.get("provenance", {}).get(f"look.{i}", {}).get("source")
            if (s.resume and Scene.is_scene(d) and Scene.open(d).fit_done() and scene.has_look("photo", i)
                    and made_from == f"{look.kind}:{look.source}"):  # not a look of another --ref / --preset
                work = Scene.open(d)
            else:
                if "photo" not in base:
                    base["photo"] = scene.photo()
                cmap = _colour_map(base["photo"], mask, look, refs, s, i)
                made["photo"] = cmap(base["photo"])
                work = _new_look_scene(scene, i, made["photo"], mask)
                if s.textures == "map":  # look 0's texture moved by the map that moved the photo
                    if "reflection" not in base:
                        base["reflection"] = scene.reflection()
                    made["reflection"] = cmap(base["reflection"])
                    work.set_reflection(made["reflection"], source=f"look 0's texture, colour map of look {i}")
                    work = Scene.open(work.root)
        times[f"recolor.{i}"] = time.perf_counter() - t
        t = time.perf_counter()
        if s.resume and work.has("reflection") and work.fit_done():
            say("  kept its texture and fit")
        else:
            if not (s.resume and work.has("reflection")) and (i == 0 or s.textures == "network"):
                reflect_scene(work, rs)
                work = Scene.open(work.root)
            times[f"reflect.{i}"] = time.perf_counter() - t
            t = time.perf_counter()
            try:
                fit_scene(work, FitSettings(budget_seconds=s.budget_seconds, max_evals=s.max_evals, seed=s.seed + i))
            except FitInterrupted:
                raise KeyboardInterrupt from None
            times[f"fit.{i}"] = time.perf_counter() - t
        work = Scene.open(work.root)
        if work.root != scene.root:
            scene = Scene.open(scene.root)
            photo = made["photo"] if "photo" in made else work.photo()
            refl = made["reflection"] if "reflection" in made and s.textures == "map" else work.reflection()
            scene.set_look(i, photo=photo, reflection=refl, source=f"{look.kind}:{look.source}")
        p = work.params()[0]
        if i == 0 and scene.looks and "fitted" in scene.looks[0]:
            # an earlier run's time-lapse replaced the scene's own set by the median: its own fit
            # is kept in timelapse.looks
            p = Params.from_dict(scene.looks[0]["fitted"])
        say(f"  energy {work.fit.get('energy', float('nan')):.4f}; wind {p.windspeed:.1f} m/s, chop {p.choppiness:.2f}, "
            f"camera {p.height:.1f} m / {p.angle:.1f} deg / fov {p.fov:.1f}")
        fitted.append(p)
    return fitted


def _new_look_scene(scene, index: int, photo: np.ndarray, mask: np.ndarray):
    """A working scene for look ``index``: its photo (lossless PNG) and the scene's mask."""
    from ..io import save_png
    from ..scene import Scene, create_scene

    d = scene.look_dir(index)
    d.mkdir(parents=True, exist_ok=True)
    src = d / "input.png"
    save_png(src, photo, compress_level=1)
    work = create_scene(src, d, force=True)
    src.unlink()
    work.set_mask(mask, source=f"scene:{scene.root}")
    return Scene.open(d)
