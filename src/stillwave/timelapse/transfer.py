"""Colour transfer: the recoloured photos a time-lapse is made of (paper §6, Fig. 9b).

Two sources of a look:

- a reference image (``--ref``): the photo is recoloured after the reference's colour
  distribution by POT's linear optimal-transport map (``ot.da.LinearTransport``: the Monge map
  between the two images' colour Gaussians, the MKL transfer of Pitie & Kokaram 2007; POT is MIT
  licensed, as this project). The reference is only a colour source: any size, any scene.
  docs/TIMELAPSE.md compares it with POT's exact and entropic transports, color-matcher's methods (GPL-3) and a
  Lab transfer built on colour-science, on the authors' own recoloured photos.
- a preset (``--preset``): a colour target we ship as numbers (:data:`PRESETS`): the photo's CIELAB
  statistics are moved to the target's mean lightness and colour, with its contrast and chroma
  scaled (and, for autumn, greens turned towards orange). No photo is involved.

The paper uses He et al. 2019 (deep, semantic colour transfer); this is the global, statistical
kind: a whole photo gets one colour map, so sky and water change together, which is what the
reflections need.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["Preset", "PRESETS", "TRANSFER_METHODS", "DEFAULT_METHOD", "recolor_like", "recolor_preset",
           "linear_map", "preset_map", "load_reference"]


@dataclass(frozen=True)
class Preset:
    """A look as numbers: CIELAB targets (L in 0..100, a and b about -100..100)."""

    lightness: float
    """target mean L*"""
    a: float
    """target mean a* (green - / red +)"""
    b: float
    """target mean b* (blue - / yellow +)"""
    contrast: float = 1.0
    """L* standard deviation scaled by this"""
    chroma: float = 1.0
    """a*, b* deviations from their mean scaled by this"""
    greens: float = 0.0
    """fraction of a green's negative a* turned positive (autumn foliage)"""
    doc: str = ""


#: The built-in looks (the numbers were chosen by eye on the bundled example and the authors' scenes).
PRESETS: dict[str, Preset] = {
    "dawn": Preset(58.0, 9.0, 10.0, 0.9, 0.8, doc="soft pink-orange morning light"),
    "golden-hour": Preset(60.0, 12.0, 34.0, 1.05, 1.1, doc="low warm sun, strong yellow-orange"),
    "dusk": Preset(36.0, 14.0, -8.0, 0.9, 0.8, doc="after sunset: darker, purple-magenta"),
    "night": Preset(20.0, 0.0, -16.0, 0.7, 0.45, doc="moonlit: dark, blue, little colour"),
    "overcast": Preset(60.0, -1.0, -2.0, 0.75, 0.4, doc="flat grey daylight, muted colours"),
    "autumn": Preset(52.0, 6.0, 24.0, 1.0, 1.15, greens=1.4, doc="foliage turned orange and red"),
}
#: Accepted spellings of the preset names.
_ALIASES = {"golden_hour": "golden-hour", "goldenhour": "golden-hour", "golden hour": "golden-hour", "golden": "golden-hour"}

#: The colour maps we accept: 'linear' is POT's optimal-transport map between the two images'
#: colour Gaussians (the Monge-Kantorovich linear map, MKL). docs/TIMELAPSE.md says why not POT's
#: exact / entropic transports (100x slower, no better) nor color-matcher's histogram methods.
#: 'regions' (stillwave.timelapse.regions, the default of `stillwave timelapse`) fits that map per
#: region: sky, land and water each after the reference's own.
TRANSFER_METHODS = ("regions", "linear")
DEFAULT_METHOD = "linear"
#: Pixels the map's statistics are estimated from (a seeded random subset of each image: the map
#: is global, so a 4K photo need not be read in full).
_SAMPLE = 200_000


def preset_names() -> list[str]:
    return list(PRESETS)


def resolve_preset(name: str) -> tuple[str, Preset]:
    key = name.strip().lower()
    key = _ALIASES.get(key, key.replace("_", "-").replace(" ", "-"))
    if key not in PRESETS:
        raise InputError(f"unknown preset {name!r}; the presets are: {', '.join(PRESETS)}")
    return key, PRESETS[key]


def load_reference(path: str | Path) -> np.ndarray:
    """A reference image as (H, W, 3) uint8 RGB, or InputError saying why it is not one."""
    from ..io import load_photo

    p = Path(path)
    if not p.is_file():
        raise InputError(f"reference image not found: {p}")
    try:
        return load_photo(p, what=f"reference image {p}")
    except InputError:
        raise
    except Exception as e:  # pragma: no cover - load_photo turns decoder errors into InputError
        raise InputError(f"reference {p} is not an image Pillow can read ({e})") from None


def _to_lab(rgb: np.ndarray) -> np.ndarray:
    import cv2

    return cv2.cvtColor(rgb.astype(np.float32) / 255.0, cv2.COLOR_RGB2LAB)


def _from_lab(lab: np.ndarray) -> np.ndarray:
    import cv2

    rgb = cv2.cvtColor(lab.astype(np.float32), cv2.COLOR_LAB2RGB)
    return np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8)


def preset_map(photo: np.ndarray, preset: Preset | str):
    """The preset's colour map for ``photo``: a function of an (H, W, 3) uint8 image, with the
    photo's CIELAB statistics fixed, so that the photo's reflection texture can be moved by the
    very map that moves the photo (:func:`recolor_preset` is ``preset_map(photo, p)(photo)``)."""
    if isinstance(preset, str):
        preset = resolve_preset(preset)[1]
    lab = _to_lab(photo)
    mean = lab.reshape(-1, 3).mean(0)
    am = float(_greens(lab, preset).mean())

    def apply(img: np.ndarray) -> np.ndarray:
        lb = lab if img is photo else _to_lab(img)
        out = np.empty_like(lb)
        out[..., 0] = np.clip((lb[..., 0] - mean[0]) * preset.contrast + preset.lightness, 0.0, 100.0)
        out[..., 1] = (_greens(lb, preset) - am) * preset.chroma + preset.a
        out[..., 2] = (lb[..., 2] - mean[2]) * preset.chroma + preset.b
        return _from_lab(out)

    return apply


def _greens(lab: np.ndarray, preset: Preset) -> np.ndarray:
    a = lab[..., 1]
    if preset.greens:
        a = a + preset.greens * np.maximum(-a, 0.0) * (lab[..., 2] > -5.0)
    return a


def recolor_preset(photo: np.ndarray, preset: Preset | str) -> np.ndarray:
    """``photo`` (H, W, 3) uint8 moved to the preset's CIELAB targets -> (H, W, 3) uint8."""
    return preset_map(photo, preset)(photo)


def _pixels(img: np.ndarray, n: int, seed: int) -> np.ndarray:
    """(n, 3) float64 in [0, 1]: a seeded sample of the image's pixels (all of them when fewer)."""
    flat = img.reshape(-1, 3)
    if len(flat) > n:
        flat = flat[np.sort(np.random.default_rng(seed).choice(len(flat), n, replace=False))]
    return flat.astype(np.float64) / 255.0


def linear_map(photo: np.ndarray, reference: np.ndarray, *, method: str = DEFAULT_METHOD, seed: int = 0):
    """The colour map that moves ``photo``'s colours to ``reference``'s (any size), as a function
    of an (H, W, 3) uint8 image: estimated once from seeded pixel samples of both images (POT,
    ``ot.da``), then applied to any image -- the photo (:func:`recolor_like`) or its reflection
    texture, which the same map then moves exactly as it moves the photo."""
    if method != "linear":
        raise InputError(f"linear_map is the 'linear' transfer, not {method!r} (regions: timelapse.regions)")
    import ot

    xs = _pixels(photo, _SAMPLE, seed)
    xt = _pixels(reference, _SAMPLE, seed + 1)
    m = ot.da.LinearTransport(reg=1e-6)
    m.fit(Xs=xs, Xt=xt)
    A, B = np.asarray(m.A_), np.asarray(m.B_).reshape(1, 3)

    def apply(img: np.ndarray) -> np.ndarray:
        flat = img.reshape(-1, 3).astype(np.float64) / 255.0
        out = flat @ A + B
        return np.clip(out.reshape(img.shape) * 255.0 + 0.5, 0, 255).astype(np.uint8)

    return apply


def recolor_like(photo: np.ndarray, reference: np.ndarray, *, method: str = DEFAULT_METHOD, seed: int = 0) -> np.ndarray:
    """``photo`` (H, W, 3) uint8 recoloured after ``reference``'s colours (any size) -> uint8.

    The map is estimated from seeded pixel samples of both images (POT, ``ot.da``) and applied
    to every pixel of the photo."""
    return linear_map(photo, reference, method=method, seed=seed)(photo)
