"""The scene folder: the contract between the stages (shared/docs/DESIGN.md).

    DIR/scene.json      schema version, photo size, file names, parameter sets, fit summary, provenance
    DIR/photo.png|jpg   the input, EXIF orientation applied
    DIR/mask.png        8-bit soft water mask (255 = water), same size as the photo
    DIR/reflection.png  reflection texture, same size as the photo
    DIR/mask_sheet.jpg  photo | mask | overlay, a quick look at the segmentation
    DIR/fit.jsonl, fit_state.json, fit.png, best.png   the parameter search's log, state and pictures
    DIR/loop.mp4, viewer.html                          what `stillwave animate` renders

Only this module writes scene.json: the stages call Scene's setters, which also own the folder's
file names (the ``*_FILE`` constants), the ``meta`` keys and the parameter sets' keys. A
time-lapse scene holds a list of parameter sets ("looks"); look ``i`` > 0 may have its own photo
and reflection texture (files keys "photo.{i}", "reflection.{i}", see :meth:`Scene.look_photo`).

Every write is atomic, so a stage interrupted half-way never leaves a file a later stage trusts.
"""

from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from . import __version__
from .balls import Ball
from .errors import InputError
from .io import atomic_write_bytes, atomic_write_text, image_header, load_mask, load_photo, load_rgb, save_png
from .masks import water_fraction
from .params import Params, params_from_json, params_to_json

__all__ = [
    "Scene", "SCHEMA", "SCHEMA_VERSION", "create_scene", "as_scene", "SCENE_FILE", "MASK_FILE", "REFLECTION_FILE",
    "MASK_SHEET_FILE", "FIT_LOG_FILE", "FIT_STATE_FILE", "FIT_PLOT_FILE", "FIT_BEST_FILE", "VIDEO_FILE", "VIEWER_FILE",
    "STAGE_FILES", "TIMELAPSE_VIDEO_FILE", "TIMELAPSE_PARAMS_FILE", "LOOKS_DIR",
]

SCHEMA = "stillwave-scene"
SCHEMA_VERSION = 1

#: The folder's file names (scene.json's "files" map keys to them; these are what the stages write).
SCENE_FILE = "scene.json"
PHOTO_FILES = ("photo.jpg", "photo.png")
MASK_FILE = "mask.png"
REFLECTION_FILE = "reflection.png"
MASK_SHEET_FILE = "mask_sheet.jpg"
FIT_LOG_FILE = "fit.jsonl"
FIT_STATE_FILE = "fit_state.json"
FIT_PLOT_FILE = "fit.png"
FIT_BEST_FILE = "best.png"
VIDEO_FILE = "loop.mp4"
VIEWER_FILE = "viewer.html"
#: What `stillwave timelapse` writes beside them: the cross-faded loop, the looks' parameter sets
#: in the authors' demo format (a list, as their config.json), and each look's working scene.
TIMELAPSE_VIDEO_FILE = "timelapse.mp4"
TIMELAPSE_PARAMS_FILE = "timelapse.json"
LOOKS_DIR = "looks"
#: What the stages after `scene` write (`animate --force` clears them).
STAGE_FILES = (MASK_FILE, REFLECTION_FILE, FIT_LOG_FILE, FIT_PLOT_FILE, FIT_BEST_FILE, VIDEO_FILE, VIEWER_FILE,
               FIT_STATE_FILE)
#: The files `animate` lists in its summary, in order (the photo's name comes from the scene).
SUMMARY_FILES = (MASK_FILE, REFLECTION_FILE, FIT_LOG_FILE, FIT_PLOT_FILE, FIT_BEST_FILE, VIDEO_FILE, VIEWER_FILE)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")




@dataclass
class Scene:
    """A scene folder on disk. Images are read lazily; setters write through atomically."""

    root: Path
    meta: dict[str, Any] = field(default_factory=dict)

    # --- opening and creating --------------------------------------------------------------
    @classmethod
    def open(cls, root: str | Path) -> "Scene":
        root = Path(root)
        f = root / SCENE_FILE
        if not root.is_dir():
            raise InputError(f"scene folder not found: {root}")
        if not f.is_file():
            raise InputError(f"{root} is not a scene folder (no scene.json); create one with `stillwave scene PHOTO -o {root}`")
        try:
            meta = json.loads(f.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise InputError(f"{f} is damaged ({e}); recreate the scene with --force") from None
        if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
            raise InputError(f"{f} is not a stillwave scene file")
        if meta.get("version") != SCHEMA_VERSION:
            raise InputError(f"{f} has schema version {meta.get('version')!r}; this program reads version {SCHEMA_VERSION}")
        return cls(root=root, meta=meta)

    @staticmethod
    def is_scene(root: str | Path) -> bool:
        return (Path(root) / SCENE_FILE).is_file()

    def file(self, name: str) -> Path:
        """``root / name``: where one of the ``*_FILE`` names lives in this folder."""
        return self.root / name

    # --- metadata -------------------------------------------------------------------------
    def save(self) -> None:
        self.meta["updated"] = _now()
        atomic_write_text(self.root / SCENE_FILE, json.dumps(self.meta, indent=2) + "\n")

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the photo."""
        p = self.meta["photo"]
        return int(p["width"]), int(p["height"])

    def path(self, key: str) -> Path | None:
        name = self.meta.get("files", {}).get(key)
        return self.root / name if name else None

    def has(self, key: str) -> bool:
        p = self.path(key)
        return p is not None and p.is_file()

    def record(self, stage: str, **info: Any) -> None:
        """Provenance: which stage ran, when, with which program version and settings."""
        self.meta.setdefault("provenance", {})[stage] = {"version": __version__, "time": _now(), **info}

    # --- images ---------------------------------------------------------------------------
    def holds_photo(self, path: str | Path) -> bool:
        """Whether the photo file at ``path`` has this scene's pixels (what ``--resume`` checks)."""
        other = load_photo(path)
        mine = self.photo()
        return other.shape == mine.shape and bool(np.array_equal(other, mine))

    def photo(self) -> np.ndarray:
        """(H, W, 3) uint8 sRGB, upright."""
        p = self.path("photo")
        if p is None or not p.is_file():
            raise InputError(f"scene {self.root} has no photo")
        return load_photo(p)

    def mask(self) -> np.ndarray:
        """(H, W) uint8, 255 = water."""
        p = self.path("mask")
        if p is None or not p.is_file():
            raise InputError(f"scene {self.root} has no water mask yet: run `stillwave segment {self.root}` or pass --mask")
        w, h = self.size
        return load_mask(p, shape=(h, w))

    def reflection(self) -> np.ndarray:
        """(H, W, 3) uint8 sRGB reflection texture."""
        p = self.path("reflection")
        if p is None or not p.is_file():
            raise InputError(f"scene {self.root} has no reflection texture yet: run `stillwave reflect {self.root}`")
        t = load_rgb(p, what="reflection texture")
        w, h = self.size
        if t.shape[:2] != (h, w):
            raise InputError(f"reflection texture {p} is {t.shape[1]}x{t.shape[0]} but the photo is {w}x{h}")
        return t

    def set_mask(self, mask: np.ndarray, *, source: str = "") -> None:
        w, h = self.size
        if mask.shape != (h, w) or mask.dtype != np.uint8:
            raise ValueError(f"mask must be ({h}, {w}) uint8, got {mask.shape} {mask.dtype}")
        save_png(self.root / MASK_FILE, mask)
        self.meta.setdefault("files", {})["mask"] = MASK_FILE
        self.meta["water_fraction"] = water_fraction(mask)
        if source:
            self.record("mask", source=source)
        self.save()

    def set_reflection(self, tex: np.ndarray, *, source: str = "") -> None:
        w, h = self.size
        if tex.shape != (h, w, 3) or tex.dtype != np.uint8:
            raise ValueError(f"reflection must be ({h}, {w}, 3) uint8, got {tex.shape} {tex.dtype}")
        save_png(self.root / REFLECTION_FILE, tex)
        self.meta.setdefault("files", {})["reflection"] = REFLECTION_FILE
        if source:
            self.record("reflection", source=source)
        self.save()

    # --- parameters -----------------------------------------------------------------------
    def params(self) -> list[Params]:
        obj = self.meta.get("params")
        if not obj:
            return []
        return params_from_json(obj, where=f"{self.root / SCENE_FILE} params")

    def set_params(self, ps: Params | Sequence[Params], *, source: str = "") -> None:
        self.meta["params"] = params_to_json(ps)
        if source:
            self.record("params", source=source)
        self.save()

    # --- objects on the water (balls) -------------------------------------------------------
    def balls(self) -> list:
        """The beach balls `render`, `view` and the viewer draw (balls.Ball), [] for none."""
        obj = self.meta.get("balls") or []
        if not isinstance(obj, list):
            raise InputError(f"{self.root / SCENE_FILE}: 'balls' must be a list")
        return [Ball.from_json(b) for b in obj]

    def set_balls(self, balls: Sequence) -> None:
        """Store the beach balls (balls.Ball; an empty list removes them)."""
        if balls:
            self.meta["balls"] = [b.to_json() for b in balls]
        else:
            self.meta.pop("balls", None)
        self.save()

    # --- the fit's summary ----------------------------------------------------------------
    @property
    def water_fraction(self) -> float | None:
        """Fraction of the photo that is water (set with the mask), or None before there is one."""
        v = self.meta.get("water_fraction")
        return None if v is None else float(v)

    @property
    def fit(self) -> dict[str, Any]:
        """The last finished fit's summary (energy, optimizer, evals, ...); {} before there is one."""
        return dict(self.meta.get("fit") or {})

    def fit_done(self) -> bool:
        """A finished fit: its summary and the parameters it wrote."""
        return bool(self.meta.get("fit")) and bool(self.params())

    def clear_fit(self) -> None:
        """Forget the previous fit's summary (a new fit has started: until it finishes the scene
        has no finished fit, so ``animate --resume`` does not keep an interrupted re-fit)."""
        if self.meta.pop("fit", None) is not None:
            self.save()

    def set_fit(self, summary: dict[str, Any], **provenance: Any) -> None:
        """Record a finished fit: its summary, its files (log, plot, best render) and provenance."""
        self.meta["fit"] = {**summary, "files": {"log": FIT_LOG_FILE, "plot": FIT_PLOT_FILE, "best": FIT_BEST_FILE}}
        self.meta.setdefault("files", {}).update(
            {"fit_log": FIT_LOG_FILE, "fit_plot": FIT_PLOT_FILE, "fit_best": FIT_BEST_FILE})
        self.record("fit", **provenance)
        self.save()

    # --- time-lapse looks -----------------------------------------------------------------
    @staticmethod
    def look_key(kind: str, index: int) -> str:
        """scene.json's files key of look ``index``'s photo or reflection ("photo", "photo.1", ...)."""
        if kind not in ("photo", "reflection"):
            raise ValueError(f"a look has a photo or a reflection, not {kind!r}")
        return kind if index == 0 else f"{kind}.{index}"

    def has_look(self, kind: str, index: int) -> bool:
        """Whether look ``index`` has its own photo / reflection texture (look 0 is the scene's)."""
        return bool(self.meta.get("files", {}).get(self.look_key(kind, index)))

    def look_photo(self, index: int) -> np.ndarray:
        """Look ``index``'s own photo, else the scene's."""
        if index == 0 or not self.has_look("photo", index):
            return self.photo()
        return load_photo(self.path(self.look_key("photo", index)), what=f"photo {index}")

    def look_reflection(self, index: int) -> np.ndarray:
        """Look ``index``'s own reflection texture, else the scene's."""
        if index == 0 or not self.has_look("reflection", index):
            return self.reflection()
        return load_rgb(self.path(self.look_key("reflection", index)), what=f"reflection texture {index}")

    def set_look(self, index: int, *, photo: np.ndarray | None = None, reflection: np.ndarray | None = None,
                 source: str = "") -> None:
        """Give look ``index`` (>= 1) its own photo and/or reflection texture (photo-sized uint8 RGB)."""
        if index < 1:
            raise ValueError("look 0 is the scene's own photo and reflection; use set_reflection")
        w, h = self.size
        for kind, img in (("photo", photo), ("reflection", reflection)):
            if img is None:
                continue
            if img.shape != (h, w, 3) or img.dtype != np.uint8:
                raise ValueError(f"{kind} {index} must be ({h}, {w}, 3) uint8, got {img.shape} {img.dtype}")
            name = f"{kind}_{index}.png"
            save_png(self.root / name, img)
            self.meta.setdefault("files", {})[self.look_key(kind, index)] = name
        if source:
            self.record(f"look.{index}", source=source)
        self.save()

    def look_dir(self, index: int) -> Path:
        """The working scene folder of time-lapse look ``index`` (its texture, fit log and state):
        ``looks/look_{index}`` (look 0 is this scene itself)."""
        if index < 1:
            raise ValueError("look 0 is the scene itself")
        return self.root / LOOKS_DIR / f"look_{index}"

    @property
    def looks(self) -> list[dict[str, Any]]:
        """The time-lapse's looks (name, colour source, per-look fit), [] for a scene without one."""
        return [dict(x) for x in (self.meta.get("timelapse", {}).get("looks") or [])]

    def set_timelapse(self, looks: Sequence[dict[str, Any]], params: Sequence[Params], *, source: str = "") -> None:
        """Record a time-lapse: one parameter set per look (scene.json's params, and the authors' demo
        format's list in TIMELAPSE_PARAMS_FILE) and what each look is (``looks``: JSON objects)."""
        from .params import params_to_demo

        if len(looks) != len(params) or len(params) < 2:
            raise ValueError(f"a time-lapse needs one parameter set per look and at least 2 looks, got "
                             f"{len(looks)} looks and {len(params)} sets")
        atomic_write_text(self.root / TIMELAPSE_PARAMS_FILE,
                          json.dumps([params_to_demo(p) for p in params], indent=2) + "\n")
        self.meta.setdefault("files", {})["timelapse_params"] = TIMELAPSE_PARAMS_FILE
        self.meta["timelapse"] = {"looks": [dict(x) for x in looks]}
        self.meta["params"] = params_to_json(list(params))
        self.record("timelapse", source=source or "stillwave timelapse")
        self.save()

    def set_timelapse_video(self) -> None:
        """Name the rendered time-lapse (TIMELAPSE_VIDEO_FILE) in scene.json's files."""
        self.meta.setdefault("files", {})["timelapse_video"] = TIMELAPSE_VIDEO_FILE
        self.save()


def as_scene(scene: "Scene | str | Path") -> Scene:
    """A Scene as it is, or the scene folder at a path opened."""
    return scene if isinstance(scene, Scene) else Scene.open(scene)


#: Every file and folder a stage writes into a scene folder (what replacing a scene removes).
OUTPUT_FILES = STAGE_FILES + (MASK_SHEET_FILE, TIMELAPSE_VIDEO_FILE, TIMELAPSE_PARAMS_FILE)


def _clear_outputs(root: Path) -> None:
    """Remove what the stages wrote into ``root`` (only stillwave's own names: nothing of the user's)."""
    import shutil

    for name in OUTPUT_FILES:
        f = root / name
        if f.is_file() or f.is_symlink():
            f.unlink()
    for pattern in ("photo_[0-9]*.png", "reflection_[0-9]*.png"):  # a time-lapse's looks
        for f in root.glob(pattern):
            f.unlink()
    looks = root / LOOKS_DIR
    if looks.is_dir() and not looks.is_symlink():
        shutil.rmtree(looks)


def create_scene(
    photo_path: str | Path,
    out: str | Path,
    *,
    mask_path: str | Path | None = None,
    reflection_path: str | Path | None = None,
    params_path: str | Path | None = None,
    force: bool = False,
) -> Scene:
    """Create a scene folder from files. Everything is validated before anything is written."""
    from .params import load_params_file
    from .provenance import sha256_file

    out = Path(out)
    photo_path = Path(photo_path)
    photo = load_photo(photo_path)
    h, w = photo.shape[:2]
    mask = load_mask(mask_path, shape=(h, w)) if mask_path else None
    refl = load_rgb(reflection_path, what="reflection texture") if reflection_path else None
    if refl is not None and refl.shape[:2] != (h, w):
        raise InputError(f"reflection texture {reflection_path} is {refl.shape[1]}x{refl.shape[0]} but the photo is {w}x{h}")
    params = load_params_file(str(params_path)) if params_path else None

    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder")
    if Scene.is_scene(out) and not force:
        raise InputError(f"{out} already holds a scene; pass --force to replace it")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create output folder {out}: {e.strerror}") from None

    if force and Scene.is_scene(out):
        # the replaced scene's outputs belong to another photo: none of them may survive into the new
        # scene (a `fit --resume` would resume the other photo's state, `animate --resume` keep its video)
        _clear_outputs(out)

    # A JPEG that needs no rotation is kept byte for byte; anything else becomes a PNG.
    fmt, orientation, mode = image_header(photo_path)
    if fmt == "JPEG" and orientation in (1, None) and mode == "RGB":
        photo_name = PHOTO_FILES[0]
        atomic_write_bytes(out / photo_name, photo_path.read_bytes())
    else:
        photo_name = PHOTO_FILES[1]
        save_png(out / photo_name, photo, compress_level=1)
    for stale in PHOTO_FILES:
        if stale != photo_name and (out / stale).exists():
            (out / stale).unlink()

    scene = Scene(
        root=out,
        meta={
            "schema": SCHEMA,
            "version": SCHEMA_VERSION,
            "created": _now(),
            "photo": {"width": w, "height": h, "source": str(photo_path), "sha256": sha256_file(out / photo_name)},
            "files": {"photo": photo_name},
        },
    )
    scene.record("scene", photo=str(photo_path))
    if mask is not None:
        scene.set_mask(mask, source=f"file:{mask_path}")
    if refl is not None:
        scene.set_reflection(refl, source=f"file:{reflection_path}")
    if params is not None:
        scene.set_params(params, source=f"file:{params_path}")
    scene.save()
    return scene
