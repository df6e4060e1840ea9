"""A person's hints on a water mask: clicks ("this is water", "this is land") or a scribble.

    stillwave segment lake/ --water 1200,900 --land 300,640      # photo pixels, repeatable
    stillwave segment lake/ --scribble marks.png                 # photo-sized: blue = water, red = land

`refine_mask(photo, mask, hints)` changes the mask only where the hints reach: a pixel takes
the class of the nearest hint, nearest in a geodesic distance over the smoothed photo (Lab),
which crossing a colour edge makes long and a homogeneous region keeps short; how far a hint
reaches depends on how sure the network was of the other class (a pixel at p = 0.5 is reached
from about twice as far as one at p = 0 or 1). The changed part's edge is aligned with the
photo by the same guided filter as the network's; elsewhere the mask stays as it was, to the
byte, and a clicked pixel ends as what the click said.

Scribble PNG: the photo's size; a pixel is a water hint where it is mostly blue (B > 127,
B > R + 64, B > G + 64), a land hint where it is mostly red (R > 127, R > G + 64, R > B + 64);
other pixels, and transparent ones (alpha < 128), are no hint. A greyscale PNG works too:
255 = water, 0 = land, anything else no hint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["Hints", "parse_point", "load_scribble", "refine_mask", "hint_maps", "photo_size"]

#: Working resolution of the refinement (longest edge, px).
WORK_EDGE = 768
#: Radius of a click, as a fraction of the working image's diagonal.
CLICK_RADIUS = 0.006
#: How far a hint reaches, in geodesic units (see `_geodesic`): about this many "strong edges".
REACH = 4.0
#: Geodesic cost of one working pixel of length (a colour step of |dLab| = 12 costs 1).
LENGTH_COST = 0.003
#: A hint reaches a pixel the network is sure of (p = 0 or 1 against it) only within this
#: share of REACH; one the network is unsure of (p = 0.5) within about two thirds of it.
SURE_REACH = 0.35


def parse_point(text: str, *, what: str = "point") -> tuple[int, int]:
    """'X,Y' (photo pixels, integers or decimals) -> (x, y)."""
    try:
        xs, ys = str(text).replace(" ", "").split(",")
        x, y = float(xs), float(ys)
    except ValueError:
        raise InputError(f"{what} {text!r}: expected X,Y in photo pixels, e.g. 1200,900") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{what} {text!r}: expected finite numbers")
    return int(round(x)), int(round(y))


@dataclass(frozen=True)
class Hints:
    """Clicks in photo pixels (x, y) and/or a scribble PNG of the photo's size."""

    water: tuple[tuple[int, int], ...] = ()
    land: tuple[tuple[int, int], ...] = ()
    scribble: str | Path | None = None

    def __bool__(self) -> bool:
        return bool(self.water or self.land or self.scribble is not None)

    @classmethod
    def from_strings(cls, water=(), land=(), scribble=None) -> "Hints":
        return cls(tuple(parse_point(s, what="--water") for s in (water or ())),
                   tuple(parse_point(s, what="--land") for s in (land or ())), scribble)

    def record(self) -> dict:
        """The hints as they go into scene.json's provenance."""
        return {"water": [list(p) for p in self.water], "land": [list(p) for p in self.land],
                "scribble": str(self.scribble) if self.scribble is not None else None}

    def validate(self, size: tuple[int, int] | None = None) -> None:
        """Raise InputError for a hint that cannot be used; size = the photo's (width, height)."""
        for kind, pts in (("water", self.water), ("land", self.land)):
            for p in pts:
                if len(p) != 2:
                    raise InputError(f"{kind} hint {p!r}: expected (x, y)")
                if size is not None:
                    w, h = size
                    x, y = p
                    if not (0 <= x < w and 0 <= y < h):
                        raise InputError(f"{kind} hint {x},{y} is outside the photo ({w}x{h} pixels: "
                                         f"x from 0 to {w - 1}, y from 0 to {h - 1})")
        if self.scribble is not None:
            f = Path(self.scribble)
            if not f.is_file():
                raise InputError(f"scribble not found: {f}")
            if size is not None:
                load_scribble(f, size)  # raises on a wrong size or no marks


def photo_size(path: str | Path) -> tuple[int, int]:
    """(width, height) of a photo file as stillwave.io.load_photo will see it (EXIF orientation
    applied), from its header: hints are checked before anything is written."""
    from PIL import Image

    from ..io import load_photo

    try:
        with Image.open(path) as im:
            w, h = im.size
            if im.getexif().get(0x0112, 1) in (5, 6, 7, 8):  # rotated by 90 degrees
                w, h = h, w
            return w, h
    except Exception:
        h, w = load_photo(path).shape[:2]  # let the loader say what is wrong
        return w, h


def load_scribble(path: str | Path, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """-> (water, land) boolean (H, W) maps of a scribble PNG; size = the photo's (width, height)."""
    from PIL import Image, UnidentifiedImageError

    try:
        im = Image.open(path)
        im.load()
    except (OSError, UnidentifiedImageError) as e:
        raise InputError(f"scribble {path}: not an image ({e})") from None
    if im.size != tuple(size):
        raise InputError(f"scribble {path} is {im.size[0]}x{im.size[1]} pixels but the photo is "
                         f"{size[0]}x{size[1]}: draw it on the photo itself (same size)")
    if im.mode in ("1", "L", "I", "I;16", "F"):
        g = np.asarray(im.convert("L"))
        water, land = g == 255, g == 0
    else:
        a = np.asarray(im.convert("RGBA")).astype(np.int16)
        r, g, b, al = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
        opaque = al >= 128
        water = opaque & (b > 127) & (b > r + 64) & (b > g + 64)
        land = opaque & (r > 127) & (r > g + 64) & (r > b + 64)
    if not (water.any() or land.any()):
        raise InputError(f"scribble {path} holds no hint: paint water blue (0,0,255) and land red (255,0,0)")
    return water, land


def hint_maps(hints: Hints, size: tuple[int, int], shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Water and land seeds (boolean, `shape` = (h, w) of the working image) of the hints on a
    photo of `size` = (W, H): clicks as small discs, the scribble resized (nearest)."""
    import cv2

    W, H = size
    h, w = shape
    sx, sy = w / W, h / H
    r = max(2, int(round(CLICK_RADIUS * math.hypot(w, h))))
    out = []
    for pts in (hints.water, hints.land):
        m = np.zeros((h, w), np.uint8)
        for x, y in pts:
            cv2.circle(m, (int((x + 0.5) * sx), int((y + 0.5) * sy)), r, 1, -1)
        out.append(m)
    if hints.scribble is not None:
        sw, sl = load_scribble(hints.scribble, size)
        for m, s in zip(out, (sw, sl)):
            # any marked photo pixel marks its working pixel (area > 0)
            small = cv2.resize(s.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA) > 0
            m |= small.astype(np.uint8)
    water, land = out[0].astype(bool), out[1].astype(bool)
    both = water & land
    return water & ~both, land & ~both


def _geodesic(lab: np.ndarray, seeds: np.ndarray, reach: float = REACH) -> np.ndarray:
    """Geodesic distance from the seeds over the 8-neighbour grid of the (h, w, 3) Lab image:
    a step costs 0.01 (length) + (|dLab| / 12)^2 (colour change), so a homogeneous region is
    crossed for almost nothing and a strong edge (|dLab| ~ 12) costs about 1."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    h, w = seeds.shape
    n = h * w
    idx = np.arange(n).reshape(h, w)
    rows, cols, vals = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        ya, yb = 0, h - dy
        xa, xb = max(0, -dx), w - max(0, dx)
        a = idx[ya:yb, xa:xb]
        b = idx[ya + dy:yb + dy, xa + dx:xb + dx]
        d = lab[ya:yb, xa:xb] - lab[ya + dy:yb + dy, xa + dx:xb + dx]
        c = LENGTH_COST * math.hypot(dy, dx) + (np.sqrt((d * d).sum(-1)) / 12.0) ** 2
        rows.append(a.ravel())
        cols.append(b.ravel())
        vals.append(c.ravel() + 1e-6)
    r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    # one virtual source joined to every seed at cost 0 (node n)
    s = np.flatnonzero(seeds.ravel())
    r = np.concatenate([r, np.full(s.size, n)])
    c = np.concatenate([c, s])
    v = np.concatenate([v, np.full(s.size, 1e-9)])
    g = coo_matrix((v, (r, c)), shape=(n + 1, n + 1)).tocsr()
    dist = dijkstra(g, directed=False, indices=n, limit=reach * 1.01)
    return dist[:n].reshape(h, w)


def refine_mask(photo: np.ndarray, mask: np.ndarray, hints: Hints, *, work_edge: int = WORK_EDGE,
                reach: float = REACH) -> np.ndarray:
    """The mask (H, W) uint8 (255 = water) refined around the hints -> a new (H, W) uint8 mask.

    Every pixel within `reach` (geodesic units, see `_geodesic`) of a hint takes the class of
    the nearest hint (water or land); its edge is then aligned with the photo by the guided
    filter. Pixels the hints do not reach keep their value, and a clicked pixel ends as what
    the click said."""
    import cv2

    from .guided import guided_upscale

    H, W = mask.shape
    if photo.shape[:2] != (H, W):
        raise ValueError(f"photo {photo.shape[:2]} and mask {mask.shape} differ in size")
    hints.validate((W, H))
    s = min(1.0, work_edge / max(H, W))
    w, h = max(1, round(W * s)), max(1, round(H * s))
    img = cv2.resize(photo, (w, h), interpolation=cv2.INTER_AREA) if s < 1 else photo
    p = (cv2.resize(mask, (w, h), interpolation=cv2.INTER_AREA) if s < 1 else mask).astype(np.float32) / 255.0
    seed_w, seed_l = hint_maps(hints, (W, H), (h, w))
    lab = cv2.cvtColor(cv2.GaussianBlur(img, (0, 0), 1.5), cv2.COLOR_RGB2LAB).astype(np.float32)
    inf = np.full((h, w), np.inf)
    d_w = _geodesic(lab, seed_w, reach) if seed_w.any() else inf
    d_l = _geodesic(lab, seed_l, reach) if seed_l.any() else inf
    # How far a hint reaches a pixel depends on how sure the network was of the other class.
    reach_w = reach * (SURE_REACH + (1 - SURE_REACH) * p)
    reach_l = reach * (SURE_REACH + (1 - SURE_REACH) * (1 - p))
    to_w = (d_w <= reach_w) & (d_w < d_l)
    to_l = (d_l <= reach_l) & (d_l <= d_w)
    prob = p.copy()
    prob[to_w], prob[to_l] = 1.0, 0.0
    # The edge of the changed part is snapped to the photo by the guided filter; pixels more
    # than a few working pixels from any change keep the mask as it was (to the byte).
    changed = (np.abs(prob - p) > 1e-6).astype(np.uint8)
    out = mask.copy()
    if changed.any():
        near = cv2.dilate(changed, np.ones((7, 7), np.uint8))
        up = guided_upscale(prob, photo, out_dtype=np.uint8)
        zone = cv2.resize(near, (W, H), interpolation=cv2.INTER_NEAREST).astype(bool)
        out[zone] = up[zone]
    for pts, v in ((hints.water, 255), (hints.land, 0)):
        for x, y in pts:
            out[y, x] = v
    return out
