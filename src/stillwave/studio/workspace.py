"""The studio's workspace: a folder of ordinary scene folders, and what the page reads of them.

Every name that comes from the page (a scene, a file) goes through :func:`scene_dir` or
:func:`scene_file`: a scene name is one plain folder name inside the workspace (no separator,
no leading dot, no ``..``, no symbolic link out of it) and a file is one of :data:`SERVED_FILES`.
Nothing here writes into a scene except :func:`create_from_upload` (a new folder, through
stillwave.scene.create_scene and so the CLI's image checks) and :func:`write_export_params`.
"""

from __future__ import annotations

import io as _io
import json
import math
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..scene import (FIT_BEST_FILE, FIT_LOG_FILE, FIT_PLOT_FILE, MASK_FILE, MASK_SHEET_FILE, REFLECTION_FILE,
                     SCENE_FILE, VIDEO_FILE, VIEWER_FILE, Scene, create_scene)

__all__ = ["SCENE_NAME", "SERVED_FILES", "EXPORT_FILES", "scene_dir", "scene_file", "list_scenes", "scene_status",
           "fit_curve", "new_scene_name", "create_from_upload", "overlay_png", "thumbnail_jpeg", "write_export_params",
           "SCRIBBLE_FILE"]

#: A scene's name: one folder name, letters, digits, space, ``_ . -``, not starting with a dot.
SCENE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 _.\-]{0,79}$")
#: What the studio writes into a scene: the exports, and the brush's hints.
EXPORT_FILES = {"video": "export_loop.mp4", "still": "export_still.png", "viewer": "export_viewer.html",
                "params": "export_params.json"}
SCRIBBLE_FILE = "studio_scribble.png"
#: The files of a scene that the page may read.
SERVED_FILES = frozenset({"photo.jpg", "photo.png", MASK_FILE, REFLECTION_FILE, FIT_BEST_FILE, FIT_PLOT_FILE,
                          MASK_SHEET_FILE, VIDEO_FILE, VIEWER_FILE, SCENE_FILE, FIT_LOG_FILE, SCRIBBLE_FILE,
                          *EXPORT_FILES.values()})
#: The stages as `stillwave animate` names them.
STAGES = ("scene", "segment", "reflect", "fit", "render", "view")


def scene_dir(workspace: Path, name: str, *, must_exist: bool = True) -> Path:
    """The folder of scene ``name`` in ``workspace``; InputError for a name that is not one plain
    folder name of the workspace (path traversal), or for no scene there."""
    if not isinstance(name, str) or not SCENE_NAME.match(name) or ".." in name or name != name.strip():
        raise InputError(f"not a scene name: {name!r}")
    root = workspace.resolve()
    d = root / name
    if d.is_symlink() or d.resolve().parent != root:
        raise InputError(f"not a scene name: {name!r}")
    if must_exist and not Scene.is_scene(d):
        raise FileNotFoundError(f"no scene {name!r} in the workspace")
    return d


def scene_file(workspace: Path, name: str, fname: str) -> Path:
    """A file of a scene that the page may read (one of SERVED_FILES)."""
    if fname not in SERVED_FILES:
        raise InputError(f"not a file the studio serves: {fname!r}")
    d = scene_dir(workspace, name)
    f = d / fname
    if f.is_symlink() or not f.is_file():
        raise FileNotFoundError(f"{name}/{fname} does not exist (yet)")
    return f


def _mtime(p: Path) -> float | None:
    try:
        return p.stat().st_mtime
    except OSError:
        return None


def list_scenes(workspace: Path) -> list[dict]:
    """The scene folders directly inside the workspace, newest first."""
    out = []
    if not workspace.is_dir():
        return out
    for d in workspace.iterdir():
        if not d.is_dir() or d.is_symlink() or not SCENE_NAME.match(d.name) or not Scene.is_scene(d):
            continue
        files = {f: True for f in (MASK_FILE, REFLECTION_FILE, FIT_BEST_FILE, VIDEO_FILE, VIEWER_FILE) if (d / f).is_file()}
        out.append({"name": d.name, "updated": _mtime(d / SCENE_FILE) or 0.0, "files": sorted(files)})
    out.sort(key=lambda s: -s["updated"])
    return out


def _fit_log_path(d: Path) -> Path | None:
    """fit.jsonl, or the running fit's temporary copy of it (the fit renames it when it ends)."""
    cands = [p for p in d.glob(".fit.*.tmp.jsonl") if p.is_file()]
    final = d / FIT_LOG_FILE
    if final.is_file():
        cands.append(final)
    return max(cands, key=lambda p: p.stat().st_mtime) if cands else None


def fit_curve(d: Path, max_points: int = 400) -> list[list[float]]:
    """[[evaluations, best energy, seconds], ...] of the scene's fit log (running or finished),
    at most ``max_points`` of them (evenly thinned, the last kept)."""
    import warnings

    from ..fit.stage import read_log

    p = _fit_log_path(d)
    if p is None:
        return []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a line being written is skipped
        try:
            recs = read_log(p)
        except OSError:  # renamed away while read
            return []
    pts = [[r.get("evals", i), r.get("best_energy"), r.get("seconds", 0.0)] for i, r in enumerate(recs)
           if isinstance(r.get("best_energy"), (int, float)) and math.isfinite(r["best_energy"])]
    if len(pts) > max_points:
        step = len(pts) / max_points
        pts = [pts[int(i * step)] for i in range(max_points - 1)] + [pts[-1]]
    return pts


def scene_status(d: Path) -> dict:
    """What the page shows of a scene: size, which stages' outputs are there and current, the
    first parameter set, the fit's summary, the files' times (to reload a changed image)."""
    from ..fit.stage import fit_is_current
    from ..io import newer
    from ..reflect.stage import reflection_is_current

    scene = Scene.open(d)
    w, h = scene.size
    has = {f: (d / f).is_file() for f in SERVED_FILES}
    try:
        refl_ok = reflection_is_current(scene)
    except Exception:
        refl_ok = False
    try:
        fit_ok = fit_is_current(scene)
    except Exception:
        fit_ok = False
    done = {
        "scene": True,
        "segment": has[MASK_FILE],
        "reflect": bool(refl_ok),
        "fit": bool(fit_ok),
        "render": has[VIDEO_FILE] and has[FIT_BEST_FILE] and newer(d / VIDEO_FILE, d / FIT_BEST_FILE),
        "view": has[VIEWER_FILE] and has[FIT_BEST_FILE] and newer(d / VIEWER_FILE, d / FIT_BEST_FILE),
    }
    for a, b in zip(STAGES, STAGES[1:]):  # a stage is up to date only when the one before it is
        done[b] = bool(done[b] and done[a])
    params = scene.params()
    fit = scene.fit or {}
    return {
        "name": d.name, "width": w, "height": h,
        "photo": scene.path("photo").name if scene.path("photo") else None,
        "done": done,
        "files": {f: _mtime(d / f) for f in sorted(SERVED_FILES) if has[f]},
        "params": params[0].to_dict() if params else None,
        "params_source": ((scene.meta.get("provenance") or {}).get("params") or {}).get("source"),
        "n_sets": len(params),
        "fit": {k: fit.get(k) for k in ("energy", "evals", "seconds", "optimizer") if k in fit},
        "water_fraction": scene.water_fraction,
        "balls": scene.meta.get("balls") if isinstance(scene.meta.get("balls"), list) else [],
    }


def new_scene_name(workspace: Path, filename: str) -> str:
    """A new scene name from an uploaded file's name: its stem, reduced to the safe characters,
    made unique in the workspace (``lake``, ``lake-2``, ...)."""
    stem = Path(str(filename).replace("\\", "/")).name
    stem = stem.rsplit(".", 1)[0] if "." in stem else stem
    base = re.sub(r"[^A-Za-z0-9_\-]+", "-", stem).strip("-_")[:40] or "photo"
    if not base[0].isalnum():
        base = "p" + base
    name, i = base, 1
    while (workspace / name).exists():
        i += 1
        name = f"{base}-{i}"
    return name


def create_from_upload(workspace: Path, data: bytes, filename: str) -> str:
    """A new scene folder in the workspace from an uploaded photo's bytes: stillwave.io's checks
    (an image at all, the pixel limit against decompression bombs, EXIF orientation, odd modes,
    the smallest size) run through create_scene; InputError names the user's file, not the
    temporary one. -> the scene's name."""
    shown = Path(str(filename).replace("\\", "/")).name or "the file"
    if not data:
        raise InputError(f"{shown} is an empty file")
    workspace.mkdir(parents=True, exist_ok=True)
    suffix = Path(shown).suffix.lower()
    if not re.fullmatch(r"\.[a-z0-9]{1,5}", suffix):
        suffix = ".img"
    tmpdir = Path(tempfile.mkdtemp(prefix=".upload-", dir=workspace))
    try:
        src = tmpdir / ("upload" + suffix)
        src.write_bytes(data)
        while True:  # the name is taken by creating its folder: two uploads never share one
            name = new_scene_name(workspace, shown)
            try:
                (workspace / name).mkdir()
                break
            except FileExistsError:
                continue
        try:
            from ..io import load_photo

            load_photo(src, what=shown)  # the loader's own message, naming the user's file
            create_scene(src, workspace / name)
        except BaseException as e:
            shutil.rmtree(workspace / name, ignore_errors=True)  # the folder this call made
            if isinstance(e, InputError):
                msg = str(e).replace(f": {src}", "").replace(f" {src}", "").replace(str(src), shown)
                raise InputError(msg) from None
            raise
        scene = Scene.open(workspace / name)
        scene.meta["photo"]["source"] = shown  # the user's name, not the temporary file's
        scene.save()
        return name
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def overlay_png(d: Path) -> bytes:
    """The scene's mask as an overlay for the photo: water tinted blue (half transparent), its
    edge drawn opaque, land fully transparent; photo-sized PNG."""
    import cv2
    from PIL import Image

    from ..masks import is_water

    scene = Scene.open(d)
    m = is_water(scene.mask())
    rgba = np.zeros(m.shape + (4,), np.uint8)
    rgba[m] = (40, 150, 255, 110)
    k = max(3, int(round(max(m.shape) / 400)) * 2 + 1)
    edge = cv2.morphologyEx(m.astype(np.uint8), cv2.MORPH_GRADIENT, np.ones((k, k), np.uint8)) > 0
    rgba[edge] = (255, 230, 0, 255)
    buf = _io.BytesIO()
    Image.fromarray(rgba).save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


def thumbnail_jpeg(d: Path, edge: int = 320) -> bytes:
    """A small JPEG of the scene's photo for the gallery."""
    from PIL import Image

    scene = Scene.open(d)
    im = Image.fromarray(scene.photo())
    im.thumbnail((edge, edge))
    buf = _io.BytesIO()
    im.save(buf, format="JPEG", quality=82)
    return buf.getvalue()


def write_export_params(d: Path, text: str) -> tuple[Path, list[dict]]:
    """Write the page's edited parameters (the viewer's "export JSON": {format, version, sets,
    balls}) as the scene's export_params.json after checking them as `render --params` will
    (stillwave.params.load_params_file); -> (the file, the balls)."""
    from ..io import atomic_write_text
    from ..params import load_params_file

    try:
        obj = json.loads(text)
    except (json.JSONDecodeError, TypeError) as e:
        raise InputError(f"the edited parameters are not JSON ({e})") from None
    if not isinstance(obj, dict):
        raise InputError("the edited parameters are not a JSON object")
    balls = obj.get("balls") or []
    if not isinstance(balls, list) or not all(isinstance(b, dict) for b in balls):
        raise InputError("balls: expected a list of {u, v, radius, color}")
    out = d / EXPORT_FILES["params"]
    with tempfile.TemporaryDirectory(dir=d, prefix=".studio-") as tmp:
        probe = Path(tmp) / "p.json"
        probe.write_text(json.dumps(obj), encoding="utf-8")
        load_params_file(str(probe))  # InputError / ParamError for a bad set
    atomic_write_text(out, json.dumps(obj, indent=2) + "\n")
    return out, balls
