"""The fit stage as a Python call: the render parameters of a scene (paper §4).

    from stillwave.fit import fit_scene, FitSettings
    out = fit_scene("lake/", FitSettings(budget_seconds=30, seed=1))

Writes the best parameters into the scene (every second while it searches, so an interrupted fit
keeps its best), fit.jsonl (one JSON line per iteration), fit_state.json (what ``resume=True``
continues from), fit.png and best.png, and the fit's summary in scene.json.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InputError, Interrupted
from ..params import Params
from ..io import newer
from ..scene import (FIT_BEST_FILE, FIT_LOG_FILE, FIT_PLOT_FILE, FIT_STATE_FILE, MASK_FILE, REFLECTION_FILE, Scene,
                     as_scene)
from .settings import FitSettings

__all__ = ["FitSettings", "FitOutput", "FitInterrupted", "fit_scene", "fit_is_current", "read_log", "scene_images"]


@dataclass(frozen=True)
class FitOutput:
    """What fit_scene found and wrote."""

    params: Params
    energy: float
    dists: float
    hist: float
    metric: str
    evals: int
    seconds: float
    optimizer: str
    files: tuple[Path, ...]

    def summary(self) -> dict[str, Any]:
        """The one JSON line `stillwave fit` prints."""
        return {"energy": self.energy, "dists": self.dists, "hist": self.hist, "metric": self.metric,
                "evals": self.evals, "seconds": round(self.seconds, 2), "optimizer": self.optimizer}


class FitInterrupted(Interrupted):
    """The fit was stopped; its best so far is saved in the scene and fit_state.json."""

    def __init__(self, root: Path, energy: float, variant: str):
        self.root, self.energy, self.variant = root, energy, variant
        super().__init__(f"interrupted; best so far (energy {energy:.4f}, {variant}) saved in {root}; "
                         f"continue with `stillwave fit {root} --resume`")


def scene_images(scene: Scene):
    """The scene's photo, mask and reflection texture as the renderer's SceneImages."""
    from ..render import SceneImages

    return SceneImages.from_arrays(scene.photo(), scene.mask(), scene.reflection())


class _Log:
    """fit.jsonl, written atomically like every other output: the lines go, one write() call each,
    to a temporary file beside it (a resumed fit's copy starts with the old log's lines), renamed
    over fit.jsonl when the fit ends or is interrupted. A fit killed outright (SIGKILL, power cut)
    leaves fit.jsonl as it was and the temporary ``.fit.*.tmp.jsonl`` behind."""

    def __init__(self, path: Path, append: bool):
        import tempfile

        from ..io import _UMASK

        self.path = Path(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=f".tmp{self.path.suffix}", dir=self.path.parent)
        self.tmp = Path(tmp)
        os.chmod(self.tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; outputs are ordinary files
        self.fd = fd
        if append and self.path.is_file():
            os.write(self.fd, self.path.read_bytes())

    def write(self, obj: dict) -> None:
        os.write(self.fd, (json.dumps(obj) + "\n").encode())

    def close(self) -> None:
        os.close(self.fd)
        os.replace(self.tmp, self.path)


def read_log(path: Path) -> list[dict]:
    """The records of a fit.jsonl. A line that is not JSON (a log cut by a kill, or damaged) is
    skipped with a warning naming it; the good lines after it are kept."""
    import warnings

    out = []
    bad = []
    if path.is_file():
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines()):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                bad.append(i + 1)
                continue
            if isinstance(rec, dict):
                out.append(rec)
            else:
                bad.append(i + 1)
    if bad:
        warnings.warn(f"{path}: skipped {len(bad)} line(s) that are not JSON records (line {', '.join(map(str, bad[:5]))}"
                      f"{', ...' if len(bad) > 5 else ''})", RuntimeWarning, stacklevel=2)
    return out


def photo_exif_fov(scene: Scene) -> float | None:
    """The vertical fov (deg) from the EXIF of the scene's photo (kept byte for byte when it is an
    upright JPEG), else of the file the scene was made from, when it still exists; else None."""
    from .priors import exif_vfov

    meta = scene.meta.get("photo") or {}
    w, h = meta.get("width"), meta.get("height")
    if not (w and h):
        h, w = scene.photo().shape[:2]
    for p in (scene.path("photo"), meta.get("source")):
        if p and Path(p).is_file():
            fov = exif_vfov(p, size=(w, h))
            if fov is not None:
                return fov
    return None


def _sigterm(signum, frame):  # pragma: no cover - exercised by the kill test in a subprocess
    raise KeyboardInterrupt


#: Seconds kept from the budget for what follows the search: fit.png (matplotlib), best.png (a full
#: render), scene.json and the interpreter's exit took 3.3-3.7 s after 60-s fits on this 2-core
#: machine (bench/fit.py; docs/FIT.md); at most FINISH_SHARE of the budget.
FINISH_SECONDS = 4.5
FINISH_SHARE = 0.1


def process_age() -> float:
    """Seconds since this process started (Linux: /proc), or 0 where that cannot be read. The CLI's
    fit starts its budget then, so that the interpreter's start and the imports (torch, numba: about
    10 s on a busy 2-core machine) count against --budget-seconds, as a user's wall clock does."""
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            start_ticks = float(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime", encoding="ascii") as f:
            uptime = float(f.read().split()[0])
        age = uptime - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return 0.0
    return age if 0.0 <= age < 86400.0 else 0.0


def fit_is_current(scene: Scene) -> bool:
    """Whether the scene has a finished fit newer than its mask and reflection texture."""
    return scene.fit_done() and newer(scene.file(FIT_BEST_FILE), scene.file(MASK_FILE), scene.file(REFLECTION_FILE))


def fit_scene(scene: Scene | str | Path, settings: FitSettings = FitSettings(), *, progress: bool = False,
              t_start: float | None = None) -> FitOutput:
    """Search the scene's render parameters and write them (and the fit's files) into it.

    ``progress``: a tqdm bar on stderr. Ctrl-C or SIGTERM (while this runs in the main thread)
    stops the search: the best so far is saved and FitInterrupted raised (resume with
    ``FitSettings(resume=True)``). ``t_start``: ``time.perf_counter()`` when the budget began (default:
    now; the CLI passes its process's start)."""
    from ..io import atomic_write_text
    from .dists import load_backbone
    from .report import save_best_png, save_fit_png
    from .search import camera_prior, estimate_params, make_energy

    t_start = time.perf_counter() if t_start is None else float(t_start)
    scene = as_scene(scene)
    images = scene_images(scene)
    root = scene.root
    state_path = scene.file(FIT_STATE_FILE)
    start = (scene.params() or [Params()])[0]
    evals0, secs0 = 0, 0.0
    if settings.resume:
        if not state_path.is_file():
            raise InputError(f"nothing to resume in {root}: no {FIT_STATE_FILE} (run `stillwave fit {root}` first)")
        try:
            st = json.loads(state_path.read_text(encoding="utf-8"))
            best = Params.from_dict(st["best"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
            raise InputError(f"{state_path} is damaged ({e}); run without --resume") from None
        start, evals0, secs0 = best, int(st.get("evals", 0)), float(st.get("seconds", 0.0))
    optimizer = settings.optimizer
    budget = settings.budget_seconds
    if budget is not None:  # what comes after the search (fit.png, best.png, scene.json, exit) is in the budget too
        budget = budget - min(FINISH_SECONDS, FINISH_SHARE * budget)
    config = dataclasses.replace(settings, budget_seconds=budget,
                                 seed=settings.seed + (evals0 if settings.resume else 0))
    exif_fov = photo_exif_fov(scene) if settings.exif and settings.camera_prior > 0 else None
    backbone = load_backbone(settings.backbone, vgg16_path=settings.vgg16)
    cheap = make_energy(images, config.energy, config, backbone)
    full = make_energy(images, "full", config, backbone)
    log = _Log(scene.file(FIT_LOG_FILE), append=settings.resume)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=settings.budget_seconds, unit="s", file=sys.stderr, dynamic_ncols=True,
                   bar_format="{desc} {bar} {n:.0f}/{total:.0f} s{postfix}", desc=f"fit ({optimizer})")
    best_now: dict = {"params": start, "energy": math.inf, "evals": evals0, "seconds": secs0, "variant": config.energy}
    last_save = [0.0]

    def save_state(final: bool = False) -> None:
        atomic_write_text(state_path, json.dumps({
            "best": best_now["params"].to_dict(), "energy": best_now["energy"], "variant": best_now["variant"],
            "evals": best_now["evals"], "seconds": best_now["seconds"], "optimizer": optimizer,
        }) + "\n")
        scene.set_params(best_now["params"], source=f"fit:{optimizer}" + ("" if final else " (in progress)"))
        last_save[0] = time.perf_counter()

    def on_best(p: Params, e: float) -> None:
        best_now.update(params=p, energy=e)
        if time.perf_counter() - last_save[0] > 1.0:
            save_state()

    def on_iteration(lg) -> None:
        variant = lg.extra.get("energy", config.energy)
        if variant != best_now["variant"]:  # the refinement began: its energies are on another scale
            best_now.update(variant=variant, energy=math.inf)
        best_now.update(evals=lg.evals, seconds=lg.seconds)
        log.write(lg.to_json())
        if bar is not None:
            bar.n = min(lg.seconds - secs0, bar.total or lg.seconds)
            bar.set_postfix_str(f" best {lg.best:.4f} ({lg.evals} evals)", refresh=True)

    import threading

    main_thread = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGTERM, _sigterm) if main_thread and hasattr(signal, "SIGTERM") else None
    scene.clear_fit()  # until this fit finishes, the scene has no finished fit (an interrupted one is not)
    try:
        res = estimate_params(images, config, start=start, backbone=backbone, on_iteration=on_iteration,
                              on_best=on_best, exif_fov=exif_fov, evals_offset=evals0, seconds_offset=secs0, energies=(cheap, full),
                              t_start=t_start)
    except KeyboardInterrupt:  # outside the search's own handling (its set-up, the final decision)
        res = None
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
        log.close()
        if bar is not None:
            bar.close()
    if res is None or res.interrupted:
        if math.isfinite(best_now["energy"]):
            save_state()
        raise FitInterrupted(root, best_now["energy"], best_now["variant"])
    best_now.update(params=res.params, energy=res.energy, evals=res.evals, seconds=res.seconds,
                    variant=res.final_variant or config.energy)
    save_state(final=True)
    cam = camera_prior(images, config, exif_fov)
    history = read_log(scene.file(FIT_LOG_FILE))
    save_fit_png(scene.file(FIT_PLOT_FILE), history, title=f"{optimizer}, energy {config.energy}")
    save_best_png(scene.file(FIT_BEST_FILE), full, res.params)
    scene.set_fit({
        "optimizer": optimizer,
        "energy": res.energy, "dists": res.dists, "hist": res.hist, "energy_variant": res.final_variant,
        "search_energy": res.search_energy, "search_variant": config.energy,
        "refine_energy": res.refine_energy, "refine_variant": config.refine if res.refine_evals else None,
        "refine_evals": res.refine_evals,
        "metric": res.metric, "backbone": backbone.name,
        "evals": res.evals, "seconds": round(res.seconds, 2), "seed": settings.seed, "colors": settings.colors,
        "terminated": res.terminated, "resumed": bool(settings.resume),
        "camera_prior": None if cam is None else cam.describe(),
        "final_views": config.final_views, "final_grid": config.final_grid,
    }, optimizer=optimizer, seed=settings.seed, budget_seconds=settings.budget_seconds, metric=res.metric)
    files = tuple(scene.file(n) for n in (FIT_LOG_FILE, FIT_STATE_FILE, FIT_PLOT_FILE, FIT_BEST_FILE))
    return FitOutput(params=res.params, energy=res.energy, dists=res.dists, hist=res.hist, metric=res.metric,
                     evals=res.evals, seconds=res.seconds, optimizer=optimizer, files=files)
