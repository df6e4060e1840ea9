"""Assemble the viewer page: template + JS + GLSL chunks + the scene's data, all inlined.

Everything the page needs travels inside the one HTML file (file:// forbids sibling files in
texImage2D): the photo, reflection texture(s) and mask as PNG data: URIs (lossless), and the
seeded wave normals as base64 float32. The page derives the wall-proxy boundary map from the
mask itself (a port of stillwave.render.camera.boundary_map; a test checks they agree). The parameter sliders
are generated from :data:`stillwave.params.PARAM_SPECS` (names, ranges, defaults, units), so
the viewer declares no default of its own.
"""

from __future__ import annotations

import base64
import io
import json
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image

from ..errors import InputError
from ..options import Validated, setting
from ..masks import WATER_THRESHOLD
from ..params import GEOMETRY_NAMES, PARAM_SPECS, Params, params_to_json
from ..render import RenderSettings

__all__ = ["ViewerSettings", "build_viewer", "build_viewer_html", "build_viewer_from_scene", "param_specs_js",
           "viewer_data"]

#: JS files in the order they are inlined, after the GLSL chunks and python_js(): spectrum.js and gl.js define one
#: global each (SWSpectrum, SWGL); the viewer's modules (js/*.js, docs/VIEWER.md "Code layout")
#: each add to the SW_VIEWER namespace that js/core.js opens; js/main.js wires them and runs last.
JS_FILES = (
    "spectrum.js",
    "gl.js",
    "js/core.js",
    "js/camera.js",
    "js/pipeline.js",
    "js/controls.js",
    "js/input.js",
    "js/maskedge.js",
    "js/api.js",
    "js/main.js",
)
#: GLSL chunk modules (glsl/*.glsl.js), one chunk each, added to SW_GLSL.
GLSL_FILES = (
    "common.glsl.js",  # the registry and include resolver: first
    "constants.glsl.js",
    "camera.glsl.js",
    "fullscreen.glsl.js",
    "phase.glsl.js",
    "fft.glsl.js",
    "fields.glsl.js",
    "downsample.glsl.js",
    "surface.glsl.js",
    "walls.glsl.js",
    "blocks.glsl.js",
    "precompute.glsl.js",
    "reflect_precomputed.glsl.js",
    "shading.glsl.js",
    "balls.glsl.js",
    "projected_grid.glsl.js",
    "grid_varyings.glsl.js",
    "photo_only.glsl.js",
    "water.glsl.js",
)


#: The offline renderer's defaults: the page's come from them, never declared twice.
_RENDER = RenderSettings()


@dataclass(frozen=True)
class ViewerSettings(Validated):
    """The renderer settings the page uses; the same names and defaults as stillwave.render's."""

    grid: int = _RENDER.grid
    """FFT grid per side, a power of two, 16..1024"""
    spectrum: str = setting(_RENDER.spectrum, choices=("elfouhaily", "phillips"))
    """wave spectrum"""
    seed: int = _RENDER.seed
    """wave phase seed"""
    loop_seconds: float = _RENDER.loop_seconds
    """loop period T in seconds"""
    march_steps: int = _RENDER.march_steps
    """steps of the reflection march (the full march and the precompute)"""
    fresnel: str = setting(_RENDER.fresnel, choices=("dielectric", "schlick"))
    """Fresnel term (dielectric: exact, n = 1.333; schlick: F0 = 0.02)"""
    mode: str = setting("precomputed", choices=("precomputed", "full"))
    """reflection: precomputed collisions (supplemental optimisation) or the full per-pixel march"""
    max_size: int = 3840
    """longest side of the images inlined in the page; larger scenes are downscaled (area filter,
    as the offline renderer's SceneImages.resized; the camera is unchanged)"""

    def validate(self) -> None:
        if self.grid < 16 or self.grid > 1024 or self.grid & (self.grid - 1):
            raise InputError(f"--grid {self.grid}: must be a power of two between 16 and 1024")
        if self.spectrum not in ("elfouhaily", "phillips"):
            raise InputError(f"--spectrum {self.spectrum!r}: choose elfouhaily or phillips")
        if self.fresnel not in ("dielectric", "schlick"):
            raise InputError(f"--fresnel {self.fresnel!r}: choose dielectric or schlick")
        if self.mode not in ("precomputed", "full"):
            raise InputError(f"--mode {self.mode!r}: choose precomputed or full")
        if not (self.loop_seconds > 0):
            raise InputError("--loop-seconds must be positive")
        if not (1 <= self.march_steps <= 512):
            raise InputError(f"--march-steps {self.march_steps}: must be between 1 and 512")
        if self.max_size < 64:
            raise InputError(f"--max-size {self.max_size}: must be at least 64")


def _pkg_text(name: str) -> str:
    return resources.files("stillwave.viewer").joinpath(name).read_text(encoding="utf-8")


def param_specs_js() -> list[dict]:
    """The slider definitions, generated from PARAM_SPECS (the only place defaults live)."""
    return [
        {
            "name": s.name,
            "default": s.default,
            "lo": s.lo,
            "hi": s.hi,
            "unit": s.unit,
            "doc": s.doc,
            "group": s.group,
            "geometry": s.name in GEOMETRY_NAMES,
        }
        for s in PARAM_SPECS
    ]


#: The offline kernel's constants the shaders use (emitted as GLSL consts; ints listed apart).
KERNEL_CONSTANTS = (
    "SH_C0", "SH_C1", "WATER_IOR", "SCHLICK_F0", "REFLECT_TEXTURE_WEIGHT", "MAX_DISTANCE",
    "MIN_REFLECT_FRACTION", "HORIZON_FADE", "FAR_WALL", "INTERSECT_STEPS",
)
OCEAN_CONSTANTS = ("MAX_SLOPE", "MIN_NORMAL_Y")
INT_CONSTANTS = ("INTERSECT_STEPS",)


def kernel_constants() -> dict[str, float]:
    """The numbers the GLSL shares with stillwave.render (kernel, shading and ocean), read from there."""
    from .. import render

    out: dict[str, float] = {n: getattr(render, n) for n in KERNEL_CONSTANTS + OCEAN_CONSTANTS}
    return {k: (int(v) if k in INT_CONSTANTS else float(v)) for k, v in out.items()}


def mask_constants() -> dict[str, float]:
    """The water rule (stillwave.masks.is_water: mask >= WATER_THRESHOLD) for the GLSL, which reads
    the mask as value / 255: MASK_WATER lies half a step below WATER_THRESHOLD / 255, so the float
    test is exactly the integer one."""
    return {"MASK_WATER": (WATER_THRESHOLD - 0.5) / 255.0}


def python_js() -> str:
    """The first lines of the page's code: the numbers its JS shares with the package (SW_PY),
    written here from Python so that the JS declares none of its own."""
    return "var SW_PY = " + json.dumps({"WATER_THRESHOLD": WATER_THRESHOLD}) + ";\n"


def _png_data_uri(img: np.ndarray) -> str:
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img)).save(buf, format="PNG", compress_level=6)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _png_uris(images: Sequence[np.ndarray]) -> list[str]:
    """_png_data_uri of each image, encoded side by side (Pillow's PNG encoder releases the GIL:
    four 1920x1080 textures took ~0.6 s each, one after the other)."""
    if len(images) < 2:
        return [_png_data_uri(a) for a in images]
    import os
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(len(images), os.cpu_count() or 1)) as pool:
        return list(pool.map(_png_data_uri, images))


#: PNG chunks a file may hold and still travel into the page as its own bytes: nothing that
#: changes how a browser shows the pixels (gamma, colour profile, transparency, palette, EXIF).
_PLAIN_PNG_CHUNKS = {b"IHDR", b"IDAT", b"IEND", b"tEXt", b"zTXt", b"iTXt", b"pHYs", b"tIME"}
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_file_uri(path: "str | Path | None", image: np.ndarray) -> str | None:
    """The data: URI of the PNG file ``path`` as it is, where its pixels are exactly ``image``
    (an 8-bit grey or RGB PNG without gamma, colour-profile, transparency or EXIF chunks, which
    a browser would apply, and whose decoding equals the array); else None (the caller encodes
    the array). A scene's textures and the looks' photos are PNG files already: their bytes
    spare the page the encoding of each again (about 0.6 s per 1920x1080 image)."""
    import struct

    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() != ".png" or not p.is_file():
        return None
    data = p.read_bytes()
    if not data.startswith(_PNG_SIGNATURE):
        return None
    channels = {0: 1, 2: 3}
    pos, ihdr = 8, None
    while pos + 8 <= len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if kind not in _PLAIN_PNG_CHUNKS:
            return None
        if kind == b"IHDR":
            ihdr = data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IEND":
            break
    if ihdr is None or len(ihdr) != 13:
        return None
    w, h, depth, ctype = struct.unpack(">IIBB", ihdr[:10])
    want_c = 1 if image.ndim == 2 else image.shape[2]
    if depth != 8 or channels.get(ctype) != want_c or (h, w) != image.shape[:2] or image.dtype != np.uint8:
        return None
    with Image.open(io.BytesIO(data)) as im:
        if not np.array_equal(np.asarray(im), image):
            return None
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def _check_images(photo: np.ndarray, mask: np.ndarray, reflection: np.ndarray, what: str) -> None:
    if photo.ndim != 3 or photo.shape[2] != 3 or photo.dtype != np.uint8:
        raise InputError(f"{what}: photo must be (H, W, 3) uint8, got {photo.shape} {photo.dtype}")
    h, w = photo.shape[:2]
    if mask.shape != (h, w) or mask.dtype != np.uint8:
        raise InputError(f"{what}: mask must be ({h}, {w}) uint8, got {mask.shape} {mask.dtype}")
    if reflection.shape != (h, w, 3) or reflection.dtype != np.uint8:
        raise InputError(f"{what}: reflection must be ({h}, {w}, 3) uint8, got {reflection.shape} {reflection.dtype}")


def viewer_data(
    photos: Sequence[np.ndarray],
    mask: np.ndarray,
    reflections: Sequence[np.ndarray],
    params: Sequence[Params],
    settings: ViewerSettings,
    *,
    title: str = "stillwave",
    photo_uris: Sequence[str | None] | None = None,
    reflection_uris: Sequence[str | None] | None = None,
    mask_uri: str | None = None,
    balls: Sequence = (),
) -> dict:
    """The JSON object the page reads (everything but the code). ``balls``: render.balls.Ball
    objects the page places on load (the scene's, as `render` draws them). ``photo_uris``,
    ``reflection_uris``, ``mask_uri``: an image's own encoded bytes as a data: URI (None: encode
    the array), used only where the images are not downscaled."""
    from ..render import gaussian_noise

    if not photos or len(photos) != len(reflections):
        raise InputError("viewer: need as many photos as reflection textures (at least one)")
    for i, (ph, rf) in enumerate(zip(photos, reflections)):
        _check_images(ph, mask, rf, f"viewer image set {i}")
    params = list(params) or [Params()]
    h, w = mask.shape
    photo_w, photo_h = w, h  # before any downscale: the pixels `stillwave segment --water X,Y` takes
    scale = settings.max_size / max(w, h)
    if scale < 1.0:
        from ..render import SceneImages

        nw, nh = max(1, round(w * scale)), max(1, round(h * scale))
        small = [SceneImages.from_arrays(p, mask, r).resized(nw, nh) for p, r in zip(photos, reflections)]
        photos, reflections, mask = [s.photo for s in small], [s.reflection for s in small], small[0].mask
        photo_uris = reflection_uris = mask_uri = None  # re-encoded below
        h, w = mask.shape
    noise = np.asarray(gaussian_noise(settings.grid, settings.seed), dtype=np.float32)  # (grid, grid, 2)
    photo_list = list(photo_uris or [None] * len(photos))
    refl_list = list(reflection_uris or [None] * len(reflections))
    todo = [(lst, k, img) for lst, imgs in ((photo_list, photos), (refl_list, reflections))
            for k, img in enumerate(imgs) if lst[k] is None]
    for (lst, k, _), uri in zip(todo, _png_uris([img for _, _, img in todo])):
        lst[k] = uri
    return {
        "title": title,
        "specs": param_specs_js(),
        "sets": [p.to_dict() for p in params],
        "settings": {
            "grid": settings.grid,
            "spectrum": settings.spectrum,
            "seed": settings.seed,
            "loop_seconds": settings.loop_seconds,
            "march_steps": settings.march_steps,
            "fresnel": settings.fresnel,
            "mode": settings.mode,
            "lod_bias": 0.0,
        },
        "width": w,
        "height": h,
        "photo_width": photo_w,
        "photo_height": photo_h,
        "photos": photo_list,
        "reflections": refl_list,
        "mask": mask_uri or _png_data_uri(mask),
        "noise": _b64(noise),
        "constants": {**kernel_constants(), **mask_constants()},
        "int_constants": list(INT_CONSTANTS),
        "export_format": params_to_json(params[0])["format"],
        "balls": [b.to_json() for b in balls],
    }


def _script_json(obj: dict) -> str:
    # safe inside <script type="application/json">: no "</" sequences
    return json.dumps(obj, separators=(",", ":")).replace("</", "<\\/")


def build_viewer_html(
    photos: Sequence[np.ndarray] | np.ndarray,
    mask: np.ndarray,
    reflections: Sequence[np.ndarray] | np.ndarray,
    params: Sequence[Params] | Params | None = None,
    settings: ViewerSettings | None = None,
    *,
    title: str = "stillwave",
    photo_uris: Sequence[str | None] | None = None,
    reflection_uris: Sequence[str | None] | None = None,
    mask_uri: str | None = None,
    balls: Sequence = (),
) -> str:
    """The whole page as one string. ``photos``/``reflections`` may be single arrays or lists
    (one per parameter set, for the time-lapse). ``photo_uris`` may give a photo's own encoded
    bytes as a data: URI (a JPEG stays a JPEG) used when the images are not downscaled."""
    if isinstance(photos, np.ndarray):
        photos = [photos]
    if isinstance(reflections, np.ndarray):
        reflections = [reflections]
    if isinstance(params, Params):
        params = [params]
    data = viewer_data(photos, mask, reflections, params or [], settings or ViewerSettings(), title=title,
                       photo_uris=photo_uris, reflection_uris=reflection_uris, mask_uri=mask_uri, balls=balls)
    template = _pkg_text("template.html")
    glsl = "\n".join(_pkg_text(f"glsl/{n}") for n in GLSL_FILES)
    js = python_js() + "\n".join(_pkg_text(n) for n in JS_FILES)
    html = template.replace("/*@TITLE@*/", _html_escape(title))
    html = html.replace("/*@DATA@*/", _script_json(data))
    html = html.replace("/*@CODE@*/", (glsl + "\n" + js).replace("</script", "<\\/script"))
    return html


def _html_escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def build_viewer_from_scene(
    scene_dir: "str | Path | Scene",
    settings: ViewerSettings | None = None,
    *,
    params: Sequence[Params] | None = None,
    quiet: bool = True,
) -> str:
    """The page for a scene folder. Several parameter sets (time-lapse looks) may come with their
    own photo and reflection texture (:meth:`stillwave.scene.Scene.look_photo`); a look without
    its own uses the scene's. ``params`` replaces the scene's parameter sets. A scene without a
    reflection texture yet uses the photo mirrored at the shore
    (stillwave.render.textures.mirror_texture), as `render` does."""
    from ..scene import as_scene

    scene = as_scene(scene_dir)
    photo = scene.photo()
    mask = scene.mask()
    if scene.has("reflection"):
        refl = scene.reflection()
    else:
        from ..render.textures import mirror_texture

        if not quiet:
            print("note: no reflection texture yet (run `stillwave reflect`); using the photo mirrored at the shore",
                  file=sys.stderr)
        refl = mirror_texture(photo, mask)
    params = list(params) if params is not None else scene.params()
    photos, refls = [photo], [refl]
    for i in range(1, len(params)):
        ph = scene.look_photo(i) if scene.has_look("photo", i) else photo
        rf = scene.look_reflection(i) if scene.has_look("reflection", i) else refl
        for a, what in ((ph, "photo"), (rf, "reflection")):
            if a.shape != photo.shape:
                raise InputError(f"scene {scene.root}: {what}.{i} is {a.shape[1]}x{a.shape[0]}, the photo {photo.shape[1]}x{photo.shape[0]}")
        photos.append(ph)
        refls.append(rf)
    # a JPEG photo travels as its own bytes (several times smaller than a PNG of it)
    uris: list[str | None] = [None] * len(photos)
    main_photo = scene.path("photo")
    if main_photo is not None and main_photo.suffix.lower() in (".jpg", ".jpeg"):
        uris = ["data:image/jpeg;base64," + base64.b64encode(main_photo.read_bytes()).decode("ascii")]
        uris += [None if scene.has_look("photo", i) else uris[0] for i in range(1, len(photos))]
    # the PNG files of the scene (looks' photos, textures, mask) travel as their own bytes too,
    # where they hold exactly the pixels shown (png_file_uri); the others are encoded
    def file_of(kind: str, i: int):
        return scene.path(kind if i == 0 else scene.look_key(kind, i))

    for i, ph in enumerate(photos):
        if uris[i] is None:
            uris[i] = uris[0] if i > 0 and not scene.has_look("photo", i) else png_file_uri(file_of("photo", i), ph)
    ruris: list[str | None] = []
    for i, rf in enumerate(refls):
        if not scene.has("reflection"):  # the mirrored stand-in: encoded
            ruris.append(None)
        elif i > 0 and not scene.has_look("reflection", i):
            ruris.append(ruris[0])
        else:
            ruris.append(png_file_uri(file_of("reflection", i), rf))
    return build_viewer_html(photos, mask, refls, params, settings, title=f"stillwave: {Path(scene.root).resolve().name}",
                             photo_uris=uris, reflection_uris=ruris, mask_uri=png_file_uri(file_of("mask", 0), mask),
                             balls=scene.balls())


def build_viewer(scene: "str | Path | Scene", out: str | Path | None = None,
                 settings: ViewerSettings = ViewerSettings(), *, params: Sequence[Params] | None = None,
                 quiet: bool = True) -> Path:
    """Write the scene's real-time viewer page to ``out`` (default: the scene's viewer.html),
    atomically; -> the path written. ``params`` replaces the scene's parameter sets."""
    from ..io import atomic_write_text
    from ..scene import VIEWER_FILE, as_scene

    scene = as_scene(scene)
    html = build_viewer_from_scene(scene, settings, params=params, quiet=quiet)
    out = Path(out) if out is not None else scene.file(VIEWER_FILE)
    atomic_write_text(out, html)
    return out
