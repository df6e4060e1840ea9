"""The render parameter set: the single source of truth for names, units, ranges and defaults.

The 21 numbers of the paper's supplemental table (wind, waves, camera, water colour and
spherical-harmonics light, levels 0 and 1) plus the FFT patch size that every parameter set
of the authors' demo carries (``geometrySize``). The optimiser's unit vector, JSON in our own
and in the demo's format, the CLI's ``--set`` and the viewer's sliders all derive from
:data:`PARAM_SPECS`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .errors import ParamError

__all__ = [
    "Params",
    "ParamSpec",
    "PARAM_SPECS",
    "PARAM_NAMES",
    "N_PARAMS",
    "params_from_json",
    "params_to_json",
    "params_to_demo",
    "params_from_demo",
    "load_params_file",
    "dump_params_file",
    "parse_set_args",
]

OWN_FORMAT = "stillwave-params"
OWN_FORMAT_VERSION = 1


def _p(default: float, lo: float, hi: float, unit: str, doc: str, group: str) -> Any:
    return field(default=default, metadata={"lo": lo, "hi": hi, "unit": unit, "doc": doc, "group": group})


@dataclass(frozen=True)
class Params:
    """One parameter set of the renderer (paper, supplemental Table 1, plus the patch size).

    Scalars only, so that every field is one slider, one ``--set NAME=VALUE`` and one
    coordinate of the optimiser's unit vector. Colours are display-referred (sRGB-encoded)
    values in [0, 1], as in the authors' demo.
    """

    windspeed: float = _p(6.0, 1.5, 30.0, "m/s", "wind speed at 10 m", "waves")
    winddir: float = _p(90.0, 0.0, 180.0, "deg", "wind direction; wind = speed*(cos, sin) in the water plane (x, z)", "waves")
    choppiness: float = _p(1.0, 0.0, 3.0, "", "horizontal displacement scale (Tessendorf's lambda)", "waves")
    height: float = _p(8.0, 1.0, 75.0, "m", "camera height above the water", "camera")
    angle: float = _p(85.0, 45.0, 105.0, "deg", "camera pitch; 90 looks at the horizon, less looks down", "camera")
    fov: float = _p(60.0, 45.0, 90.0, "deg", "vertical field of view", "camera")
    oc_r: float = _p(0.35, 0.0, 1.0, "", "water (refraction) colour, red", "colour")
    oc_g: float = _p(0.45, 0.0, 1.0, "", "water (refraction) colour, green", "colour")
    oc_b: float = _p(0.50, 0.0, 1.0, "", "water (refraction) colour, blue", "colour")
    sh0_r: float = _p(1.6, 0.0, 2.0, "", "SH level 0 (Y00) coefficient, red", "light")
    sh0_g: float = _p(1.7, 0.0, 2.0, "", "SH level 0 (Y00) coefficient, green", "light")
    sh0_b: float = _p(1.9, 0.0, 2.0, "", "SH level 0 (Y00) coefficient, blue", "light")
    sh1z_r: float = _p(0.0, -1.0, 1.0, "", "SH level 1, Y1(z) coefficient, red", "light")
    sh1z_g: float = _p(0.0, -1.0, 1.0, "", "SH level 1, Y1(z) coefficient, green", "light")
    sh1z_b: float = _p(0.0, -1.0, 1.0, "", "SH level 1, Y1(z) coefficient, blue", "light")
    sh1x_r: float = _p(0.0, -1.0, 1.0, "", "SH level 1, Y1(x) coefficient, red", "light")
    sh1x_g: float = _p(0.0, -1.0, 1.0, "", "SH level 1, Y1(x) coefficient, green", "light")
    sh1x_b: float = _p(0.0, -1.0, 1.0, "", "SH level 1, Y1(x) coefficient, blue", "light")
    sh1y_r: float = _p(0.3, -1.0, 1.0, "", "SH level 1, Y1(y) coefficient, red", "light")
    sh1y_g: float = _p(0.3, -1.0, 1.0, "", "SH level 1, Y1(y) coefficient, green", "light")
    sh1y_b: float = _p(0.3, -1.0, 1.0, "", "SH level 1, Y1(y) coefficient, blue", "light")
    patch_size: float = _p(512.0, 256.0, 2048.0, "m", "FFT patch size (the demo's geometrySize)", "waves")

    def __post_init__(self) -> None:
        for spec in PARAM_SPECS_LAZY():
            v = getattr(self, spec.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ParamError(f"parameter {spec.name}: expected a number, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                raise ParamError(f"parameter {spec.name}: value {v} is not finite (allowed range [{spec.lo:g}, {spec.hi:g}])")
            if v < spec.lo or v > spec.hi:
                raise ParamError(
                    f"parameter {spec.name}: value {v:g} is outside the allowed range [{spec.lo:g}, {spec.hi:g}] {spec.unit}".rstrip()
                )
            object.__setattr__(self, spec.name, v)

    # --- views -----------------------------------------------------------------------------
    @property
    def water_color(self) -> np.ndarray:
        """(3,) float64 water colour, sRGB-encoded."""
        return np.array([self.oc_r, self.oc_g, self.oc_b])

    @property
    def sh(self) -> np.ndarray:
        """(4, 3) float64 SH coefficients: rows Y00, Y1(z), Y1(x), Y1(y); columns RGB."""
        return np.array(
            [
                [self.sh0_r, self.sh0_g, self.sh0_b],
                [self.sh1z_r, self.sh1z_g, self.sh1z_b],
                [self.sh1x_r, self.sh1x_g, self.sh1x_b],
                [self.sh1y_r, self.sh1y_g, self.sh1y_b],
            ]
        )

    def replace(self, **changes: float) -> "Params":
        """A copy with some fields changed (names or demo aliases), validated."""
        resolved = {resolve_name(k): v for k, v in changes.items()}
        return dataclasses.replace(self, **resolved)

    def with_colors(self, water_color: Sequence[float], sh: np.ndarray) -> "Params":
        """A copy with the water colour (3,) and SH (4, 3) replaced, clipped to their ranges."""
        sh = np.asarray(sh, dtype=np.float64).reshape(4, 3)
        vals: dict[str, float] = {}
        for c, ch in enumerate("rgb"):
            vals[f"oc_{ch}"] = float(water_color[c])
            vals[f"sh0_{ch}"] = float(sh[0, c])
            vals[f"sh1z_{ch}"] = float(sh[1, c])
            vals[f"sh1x_{ch}"] = float(sh[2, c])
            vals[f"sh1y_{ch}"] = float(sh[3, c])
        return Params.from_dict(vals, base=self, clip=True)

    def to_dict(self) -> dict[str, float]:
        return {s.name: getattr(self, s.name) for s in PARAM_SPECS}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, base: "Params | None" = None, clip: bool = False) -> "Params":
        """Build from a name->value mapping; unknown names are an error; missing ones come from ``base``."""
        base = base if base is not None else cls()
        values = base.to_dict()
        for k, v in d.items():
            name = resolve_name(k)
            spec = SPEC_BY_NAME[name]
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise ParamError(f"parameter {name}: expected a number, got {v!r}") from None
            if clip and math.isfinite(fv):
                fv = min(max(fv, spec.lo), spec.hi)
            values[name] = fv
        return cls(**values)

    # --- unit vector -----------------------------------------------------------------------
    def to_unit(self) -> np.ndarray:
        """(22,) float64 in [0, 1]^22, in :data:`PARAM_NAMES` order."""
        return np.array([(getattr(self, s.name) - s.lo) / (s.hi - s.lo) for s in PARAM_SPECS])

    @classmethod
    def from_unit(cls, u: Sequence[float] | np.ndarray, *, clip: bool = True) -> "Params":
        """Inverse of :meth:`to_unit`. With ``clip`` the vector is clipped into [0, 1] first."""
        u = np.asarray(u, dtype=np.float64)
        if u.shape != (N_PARAMS,):
            raise ParamError(f"unit vector: expected shape ({N_PARAMS},), got {u.shape}")
        if clip:
            u = np.clip(u, 0.0, 1.0)
        vals = {}
        for s, x in zip(PARAM_SPECS, u):
            v = s.lo + float(x) * (s.hi - s.lo)
            # exact round trip at the ends despite floating point
            if x == 1.0:
                v = s.hi
            elif x == 0.0:
                v = s.lo
            vals[s.name] = min(max(v, s.lo), s.hi) if clip else v
        return cls(**vals)


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: float
    lo: float
    hi: float
    unit: str
    doc: str
    group: str


def _build_specs() -> tuple[ParamSpec, ...]:
    out = []
    for f in dataclasses.fields(Params):
        m = f.metadata
        out.append(ParamSpec(f.name, float(f.default), m["lo"], m["hi"], m["unit"], m["doc"], m["group"]))
    return tuple(out)


_SPECS_CACHE: list[tuple[ParamSpec, ...]] = []


def PARAM_SPECS_LAZY() -> tuple[ParamSpec, ...]:  # noqa: N802 - used during class construction
    if not _SPECS_CACHE:
        _SPECS_CACHE.append(_build_specs())
    return _SPECS_CACHE[0]


PARAM_SPECS: tuple[ParamSpec, ...] = PARAM_SPECS_LAZY()
PARAM_NAMES: tuple[str, ...] = tuple(s.name for s in PARAM_SPECS)
N_PARAMS = len(PARAM_SPECS)
SPEC_BY_NAME = {s.name: s for s in PARAM_SPECS}

#: Names accepted beside the field names (the demo's key for the patch size, and spellings people use).
ALIASES = {
    "geometrySize": "patch_size",
    "geometry_size": "patch_size",
    "wind_speed": "windspeed",
    "wind_dir": "winddir",
    "wind_direction": "winddir",
    "camera_height": "height",
    "camera_angle": "angle",
}

#: The parameters that shape the geometry (the search's own space once colours are solved).
GEOMETRY_NAMES = ("windspeed", "winddir", "choppiness", "height", "angle", "fov", "patch_size")
#: The 15 colour numbers that are linear in the shading (water colour and SH).
COLOR_NAMES = tuple(n for n in PARAM_NAMES if n not in GEOMETRY_NAMES)


def resolve_name(name: str) -> str:
    if name in SPEC_BY_NAME:
        return name
    if name in ALIASES:
        return ALIASES[name]
    raise ParamError(f"unknown parameter {name!r}; known: {', '.join(PARAM_NAMES)}")


# --- the authors' demo format ---------------------------------------------------------------
_SH_ROWS = ("sh0", "sh1z", "sh1x", "sh1y")


def params_to_demo(p: Params) -> dict[str, Any]:
    """The demo's JSON object: windspeed, winddir, choppiness, height, angle, fov, geometrySize, oc[3], sh[27]."""
    sh = []
    for row in _SH_ROWS:
        sh.extend(getattr(p, f"{row}_{c}") for c in "rgb")
    sh.extend([0.0] * (27 - len(sh)))  # the five l=2 RGB triples are unused
    return {
        "windspeed": p.windspeed,
        "winddir": p.winddir,
        "choppiness": p.choppiness,
        "height": p.height,
        "angle": p.angle,
        "fov": p.fov,
        "geometrySize": p.patch_size,
        "oc": [p.oc_r, p.oc_g, p.oc_b],
        "sh": sh,
    }


_DEMO_KEYS = ("windspeed", "winddir", "choppiness", "height", "angle", "fov", "geometrySize", "oc", "sh")


def params_from_demo(obj: Mapping[str, Any], *, where: str = "demo JSON") -> Params:
    if not isinstance(obj, Mapping):
        raise ParamError(f"{where}: expected an object with keys {', '.join(_DEMO_KEYS)}, got {type(obj).__name__}")
    missing = [k for k in _DEMO_KEYS if k not in obj]
    if missing:
        raise ParamError(f"{where}: missing key(s) {', '.join(missing)}")
    oc, sh = obj["oc"], obj["sh"]
    if not isinstance(oc, Sequence) or isinstance(oc, str) or len(oc) != 3:
        raise ParamError(f"{where}: 'oc' must be a list of 3 numbers, got {oc!r}")
    if not isinstance(sh, Sequence) or isinstance(sh, str) or len(sh) != 27:
        got = len(sh) if isinstance(sh, Sequence) else type(sh).__name__
        raise ParamError(f"{where}: 'sh' must be a list of 27 numbers (9 RGB triples), got {got}")
    vals: dict[str, Any] = {k: obj[k] for k in ("windspeed", "winddir", "choppiness", "height", "angle", "fov")}
    vals["patch_size"] = obj["geometrySize"]
    for c, ch in enumerate("rgb"):
        vals[f"oc_{ch}"] = oc[c]
    for r, row in enumerate(_SH_ROWS):
        for c, ch in enumerate("rgb"):
            vals[f"{row}_{ch}"] = sh[3 * r + c]
    for i, v in enumerate(sh[12:]):
        try:
            nonzero = float(v) != 0.0
        except (TypeError, ValueError):
            raise ParamError(f"{where}: sh[{12 + i}] is not a number: {v!r}") from None
        if nonzero:
            raise ParamError(f"{where}: sh[{12 + i}] = {v}: only SH levels 0 and 1 (the first 12 numbers) are supported")
    return _from_plain(vals, where)


def _from_plain(vals: Mapping[str, Any], where: str) -> Params:
    clean = {}
    for k, v in vals.items():
        name = resolve_name(k)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParamError(f"{where}: parameter {name}: expected a number, got {v!r}")
        clean[name] = float(v)
    missing = [n for n in PARAM_NAMES if n not in clean]
    if missing:
        raise ParamError(f"{where}: missing parameter(s) {', '.join(missing)}")
    try:
        return Params(**clean)
    except ParamError as e:
        raise ParamError(f"{where}: {e}") from None


# --- our own format -------------------------------------------------------------------------
def params_to_json(ps: Params | Sequence[Params]) -> dict[str, Any]:
    """Our format: {"format": "stillwave-params", "version": 1, "sets": [{name: value, ...}, ...]}."""
    sets = [ps] if isinstance(ps, Params) else list(ps)
    return {"format": OWN_FORMAT, "version": OWN_FORMAT_VERSION, "sets": [p.to_dict() for p in sets]}


def params_from_json(obj: Any, *, where: str = "parameters") -> list[Params]:
    """Parse either format (ours, or the demo's object or list of objects) into a list of Params."""
    if isinstance(obj, Mapping) and obj.get("format") == OWN_FORMAT:
        if obj.get("version") != OWN_FORMAT_VERSION:
            raise ParamError(f"{where}: unsupported version {obj.get('version')!r} (this program reads version {OWN_FORMAT_VERSION})")
        sets = obj.get("sets")
        if not isinstance(sets, list) or not sets:
            raise ParamError(f"{where}: 'sets' must be a non-empty list")
        out = []
        for i, s in enumerate(sets):
            if not isinstance(s, Mapping):
                raise ParamError(f"{where}: set {i} is not an object")
            out.append(_from_plain(s, f"{where}, set {i}"))
        return out
    if isinstance(obj, list):
        if not obj:
            raise ParamError(f"{where}: empty list of parameter sets")
        return [params_from_demo(o, where=f"{where}, item {i}") for i, o in enumerate(obj)]
    if isinstance(obj, Mapping):
        return [params_from_demo(obj, where=where)]
    raise ParamError(f"{where}: expected a JSON object or list, got {type(obj).__name__}")


def load_params_file(path: str) -> list[Params]:
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except FileNotFoundError:
        raise ParamError(f"parameter file not found: {path}") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as e:
        raise ParamError(f"cannot read parameter file {path}: {e}") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise ParamError(f"{path}: not valid JSON ({e.msg} at line {e.lineno}, column {e.colno})") from None
    return params_from_json(obj, where=str(path))


def dump_params_file(path: str, ps: Params | Sequence[Params], *, demo: bool = False) -> None:
    from .io import atomic_write_text

    if demo:
        sets = [ps] if isinstance(ps, Params) else list(ps)
        obj: Any = params_to_demo(sets[0]) if len(sets) == 1 else [params_to_demo(p) for p in sets]
    else:
        obj = params_to_json(ps)
    atomic_write_text(path, json.dumps(obj, indent=2) + "\n")


def parse_set_args(items: Iterable[str], base: Params) -> Params:
    """Apply ``--set NAME=VALUE`` edits to ``base``."""
    changes: dict[str, float] = {}
    for item in items:
        if "=" not in item:
            raise ParamError(f"--set {item!r}: expected NAME=VALUE, e.g. --set windspeed=12")
        k, v = item.split("=", 1)
        name = resolve_name(k.strip())
        try:
            changes[name] = float(v)
        except ValueError:
            raise ParamError(f"--set {item!r}: {v!r} is not a number") from None
    return Params.from_dict(changes, base=base)
