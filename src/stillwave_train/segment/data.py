"""Training data for the water network (supplemental, "Dataset for water segmentation").

Two kinds of samples, as in the paper's augmentation:
- synthetic composites: water rendered by our own renderer with random parameters under a
  real photo's sky and shore (a random shoreline; the reflection texture is the photo
  flipped about it; now and then a piece of another photo floats on the water as a
  foreground object); the label is exact;
- real photos with pseudo-labels from the original ADE20K model where it is confident
  (probability > 0.9 is water, < 0.1 is not, anything between is ignored).
"""

from __future__ import annotations

import colorsys
import math
import re
from pathlib import Path

import cv2
import numpy as np

from stillwave.masks import is_water

__all__ = ["registry_photos", "shared_photos", "load_small", "random_params", "make_composite",
           "pseudo_label", "augment_dry", "IGNORE", "EVAL_PHOTOS"]

#: Label value for pixels that carry no supervision.
IGNORE = 255
#: Real photos held out of training: the bench scores them against hand-made masks.
EVAL_PHOTOS = ("plasma-summer_1am", "kodak-kodim06", "kodak-kodim22", "lomiri-Bridge_by_Sander_Klootwijk")
_EVAL_KEYS = ("summer_1am", "kodim06", "kodim22", "bridge_by_sander")

_IMG = (".jpg", ".jpeg", ".png")


def _held_out(path: Path) -> bool:
    s = str(path).lower()
    return any(k in s for k in _EVAL_KEYS)


def shared_photos(root: str | Path = "../shared/photos", *, include_eval: bool = False) -> list[Path]:
    root = Path(root)
    if not root.is_dir():
        return []
    out = sorted(p for p in root.iterdir() if p.suffix.lower() in _IMG)
    return out if include_eval else [p for p in out if not _held_out(p)]


def registry_photos(*, include_eval: bool = False) -> list[Path]:
    """Photos installed by Debian packages (plasma-workspace-wallpapers, lomiri wallpapers):
    one file per wallpaper, the size nearest 1920 px wide."""
    out: list[Path] = []
    wall = Path("/usr/share/wallpapers")
    if wall.is_dir():
        for d in sorted(wall.iterdir()):
            imgs = [p for p in (d / "contents" / "images").glob("*") if p.suffix.lower() in _IMG]
            if not imgs:
                continue

            def width(p: Path) -> int:
                m = re.match(r"(\d+)x(\d+)", p.stem)
                return int(m.group(1)) if m else 10**6

            out.append(min(imgs, key=lambda p: abs(width(p) - 1920)))
    bg = Path("/usr/share/backgrounds")
    if bg.is_dir():
        out += sorted(p for p in bg.iterdir() if p.suffix.lower() in _IMG)
    return out if include_eval else [p for p in out if not _held_out(p)]


def load_small(path: str | Path, longest: int = 1024) -> np.ndarray:
    """(h, w, 3) uint8 sRGB, upright, longest edge at most `longest`."""
    from stillwave.io import load_photo

    img = load_photo(path)
    h, w = img.shape[:2]
    s = longest / max(h, w)
    if s < 1:
        img = cv2.resize(img, (max(1, round(w * s)), max(1, round(h * s))), interpolation=cv2.INTER_AREA)
    return img


def pseudo_label(prob: np.ndarray, *, lo: float = 0.1, hi: float = 0.9) -> np.ndarray:
    """(H, W) teacher probability -> uint8 label: 1 water, 0 not, IGNORE where unsure."""
    lab = np.full(prob.shape, IGNORE, np.uint8)
    lab[prob > hi] = 1
    lab[prob < lo] = 0
    return lab


def random_params(rng: np.random.Generator, *, angle: float | None = None):
    """Random renderer parameters from the valid ranges; the water colour from a bluish,
    not too bright or vivid HSV subspace; SH from random colours on the upper hemisphere
    (supplemental, "Dataset for texture image generation")."""
    from stillwave.params import PARAM_NAMES, Params

    u = rng.random(len(PARAM_NAMES))
    p = Params.from_unit(u)
    h = rng.uniform(0.42, 0.66)
    s = rng.uniform(0.2, 0.8)
    v = rng.uniform(0.05, 0.5)
    oc = colorsys.hsv_to_rgb(h, s, v)
    # Fit real SH (l <= 1) to a few random sky colours on the upper hemisphere.
    n = 6
    th = rng.uniform(0, 2 * math.pi, n)
    el = rng.uniform(0.05, 1.4, n)
    d = np.stack([np.cos(el) * np.cos(th), np.sin(el), np.cos(el) * np.sin(th)], 1)  # x, y(up), z
    base = rng.uniform(0.12, 0.5, 3)
    cols = np.clip(base[None] * rng.uniform(0.6, 1.4, (n, 1)) + rng.normal(0, 0.1, (n, 3)), 0, 1.5)
    Y = np.stack([np.full(n, 0.5 / math.sqrt(math.pi)), *(math.sqrt(3 / (4 * math.pi)) * d[:, k] for k in (2, 0, 1))], 1)
    coef, *_ = np.linalg.lstsq(Y, cols, rcond=None)  # (4, 3): Y00, Y1(z), Y1(x), Y1(y)
    vals = {f: getattr(p, f) for f in PARAM_NAMES}
    vals.update(oc_r=oc[0], oc_g=oc[1], oc_b=oc[2])
    sh_names = [n_ for n_ in PARAM_NAMES if n_.startswith("sh")]
    flat = coef.reshape(-1)
    for name, c in zip(sh_names, flat):
        vals[name] = float(c)
    if angle is not None:
        vals["angle"] = float(angle)
    return Params.from_dict({k: float(v) for k, v in vals.items()}, clip=True)


def _shoreline(rng: np.random.Generator, w: int, top: float, bottom: float, h: int) -> np.ndarray:
    """Row of the water's upper boundary per column: a base line, gentle waves and, now and
    then, a headland or a straight sea horizon."""
    x = np.linspace(0, 1, w)
    y0 = rng.uniform(top, bottom)
    kind = rng.random()
    if kind < 0.3:  # sea horizon: straight, slightly tilted
        y = y0 + rng.uniform(-0.03, 0.03) * (x - 0.5)
    else:
        y = np.full(w, y0)
        for _ in range(rng.integers(1, 5)):
            f = rng.uniform(0.5, 8)
            y += rng.uniform(0, 0.05) / math.sqrt(f) * np.sin(2 * math.pi * f * x + rng.uniform(0, 6.3))
        if kind > 0.75:  # a headland reaching into the water
            c, wd, ht = rng.uniform(0, 1), rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.25)
            y += ht * np.clip(1 - np.abs(x - c) / wd, 0, 1) ** rng.uniform(0.5, 2)
        y += np.cumsum(rng.normal(0, 0.002, w))  # rough, natural edge
    return np.clip(y, 0.02, 0.98) * h


def make_composite(sky: np.ndarray, rng: np.random.Generator, size: int = 384, *, objects: np.ndarray | None = None,
                   sky_water: np.ndarray | None = None, settings=None, haze: float = 0.0,
                   recolour: float = 0.0, posts: float = 0.0, foreground: float = 0.0,
                   calm: float = 0.0, objects_water: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One synthetic training pair. sky: (h, w, 3) uint8, a real photo for the sky and shore;
    sky_water: (h, w) uint8, the original model's water probability (255 = 1) on it: the
    photo's own water, where it shows above the new shoreline, is labelled IGNORE (not "dry").
    haze / recolour: probabilities of the dry-land augmentations (`augment_dry`; 0: none,
    and the random stream is then exactly the one without them); posts: probability of reeds
    and posts standing in the water (`_paste_posts`; 0: none, the same stream); foreground:
    probability of dry ground in front of the water (`_paste_foreground`: a beach, bank or
    pier between the camera and the water; 0: none, the same stream); calm: probability of
    still water (low wind and chop: a near-exact mirror of the shore; 0: none, the same stream);
    objects_water: the teacher's water probability on `objects` (uint8, as sky_water): the
    foreground's texture is then taken only from a strip the teacher calls dry.
    -> (image (size, size, 3) uint8 sRGB, label (size, size) uint8: 1 water, 0 not, IGNORE)."""
    from stillwave.render import RenderSettings, SceneImages, render_frame

    H = W = size
    h, w = sky.shape[:2]
    # A random square-ish crop of the photo, scaled to the frame.
    s = rng.uniform(0.45, 1.0) * min(h, w)
    cy, cx = rng.uniform(0, h - s), rng.uniform(0, w - s)
    crop = sky[int(cy) : int(cy + s), int(cx) : int(cx + s)]
    wcrop = sky_water[int(cy) : int(cy + s), int(cx) : int(cx + s)] if sky_water is not None else None
    if rng.random() < 0.5:
        crop = crop[:, ::-1]
        wcrop = wcrop[:, ::-1] if wcrop is not None else None
    frame = cv2.resize(np.ascontiguousarray(crop), (W, H), interpolation=cv2.INTER_AREA)
    if haze > 0 or recolour > 0:
        frame = augment_dry(frame, rng, haze=haze, recolour=recolour)

    # Camera first: the shoreline must lie below its horizon, or the renderer draws no water.
    from stillwave.params import SPEC_BY_NAME

    fov = rng.uniform(SPEC_BY_NAME["fov"].lo, SPEC_BY_NAME["fov"].hi)
    angle = rng.uniform(75.0, 96.0) if rng.random() < 0.8 else rng.uniform(SPEC_BY_NAME["angle"].lo, 100.0)
    yh = math.tan(math.radians(90.0 - angle)) / math.tan(math.radians(fov / 2))  # horizon NDC y
    hrow = (1 - yh) / 2  # fraction of the height
    top = max(0.12, hrow + 0.03)
    if top > 0.85:
        angle, top = 88.0, max(0.12, (1 - math.tan(math.radians(2.0)) / math.tan(math.radians(fov / 2))) / 2 + 0.03)
    yb = _shoreline(rng, W, top / 1.0, min(0.88, top + 0.45), H) / H
    shore = np.clip(yb * H, 1, H - 1)
    rows = np.arange(H)[:, None]
    mask = (rows >= shore[None, :]).astype(np.uint8) * 255
    # Reflection: the photo flipped about the shoreline, column by column.
    src_r = np.clip(2 * shore[None, :] - rows - 1, 0, H - 1).astype(np.int64)
    refl = frame[src_r, np.arange(W)[None, :]]
    params = random_params(rng, angle=angle).replace(fov=fov)
    if calm > 0 and rng.random() < calm:
        # Calm water: little wind, little chop, so the reflection is a near-exact mirror (without
        # such composites the network calls the mirror image of land in a still lake dry).
        params = params.replace(windspeed=float(rng.uniform(1.5, 3.5)), choppiness=float(rng.uniform(0.0, 0.6)))
    st = settings or RenderSettings(grid=256, seed=int(rng.integers(1 << 30)), march_steps=24)
    img = render_frame(SceneImages.from_arrays(frame, mask, refl), params, float(rng.uniform(0, 8)), size=(W, H),
                       settings=st)
    label = is_water(mask).astype(np.uint8)
    if objects is not None and rng.random() < 0.35:
        img, label = _paste_objects(img, label, objects, rng)
    if posts > 0 and rng.random() < posts:
        img, label = _paste_posts(img, label, shore, frame, rng)
    if foreground > 0 and rng.random() < foreground:
        if objects is not None:
            img, label = _paste_foreground(img, label, shore, objects, rng, src_water=objects_water)
        else:
            img, label = _paste_foreground(img, label, shore, frame, rng)
    if wcrop is not None:
        wf = cv2.resize(np.ascontiguousarray(wcrop), (W, H), interpolation=cv2.INTER_LINEAR)
        dry = ~is_water(mask)
        wet = (wf >= 26) & dry  # P(water) >= 0.1 under the original model, above the shoreline
        label[(cv2.dilate(wet.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0) & dry] = IGNORE
    return np.ascontiguousarray(img), label


def augment_dry(frame: np.ndarray, rng: np.random.Generator, *, haze: float = 0.0, recolour: float = 0.0) -> np.ndarray:
    """Make the sky/shore photo look more like water without being water, so the network
    must use where a region is (below a shoreline, mirroring it), not only its colour:
    - haze (with probability `haze`): atmospheric perspective, a blend towards a bluish grey
      that is strongest at the top (distant hills fade into blue haze);
    - recolour (with probability `recolour`): a hue rotation, saturation and brightness change
      of the whole photo (blue or dark land, grey fields).
    The reflection is made from the augmented photo, as a real lake would mirror it."""
    f = frame.astype(np.float32)
    H = f.shape[0]
    if recolour > 0 and rng.random() < recolour:
        hsv = cv2.cvtColor(np.clip(f, 0, 255).astype(np.uint8), cv2.COLOR_RGB2HSV).astype(np.float32)
        hsv[..., 0] = (hsv[..., 0] + rng.uniform(0, 180)) % 180
        hsv[..., 1] *= rng.uniform(0.3, 1.3)
        hsv[..., 2] *= rng.uniform(0.45, 1.1)
        f = cv2.cvtColor(np.clip(hsv, 0, 255).astype(np.uint8), cv2.COLOR_HSV2RGB).astype(np.float32)
    if haze > 0 and rng.random() < haze:
        c = np.array(colorsys.hsv_to_rgb(rng.uniform(0.52, 0.66), rng.uniform(0.05, 0.4), rng.uniform(0.5, 0.95)),
                     np.float32) * 255.0
        reach, amax, gamma = rng.uniform(0.4, 1.0), rng.uniform(0.3, 0.85), rng.uniform(0.5, 2.0)
        a = amax * np.clip(1.0 - np.arange(H, dtype=np.float32) / (reach * H), 0.0, 1.0) ** gamma
        f = f * (1.0 - a[:, None, None]) + c[None, None, :] * a[:, None, None]
    return np.clip(f + 0.5, 0, 255).astype(np.uint8)


def _paste_posts(img, label, shore, frame, rng):
    """Reeds and posts standing in the water (without them the network takes reeds, such as the
    bundled example's, for water): thin, near-vertical strokes from below the water's top edge up past it or
    ending in the water, coloured like the shore (dark stems, weathered wood), labelled
    not-water; their mirror image in the water is left to the water (a real reflection)."""
    img, label = img.copy(), label.copy()
    H, W = label.shape
    land = frame[: max(2, int(shore.min()))].reshape(-1, 3)
    n = int(rng.integers(3, 40))
    reeds = rng.random() < 0.6  # a reed bed: many thin stems in one stretch; else a few posts
    x0 = rng.uniform(0, W)
    for _ in range(n):
        x = (x0 + rng.normal(0, W * 0.08)) % W if reeds else rng.uniform(0, W)
        top_y = float(shore[int(x)])
        depth = rng.uniform(0.02, 0.35) * (H - top_y)
        foot = min(H - 1.0, top_y + depth)
        height = rng.uniform(0.01, 0.12) * H if reeds else rng.uniform(0.02, 0.2) * H
        head = foot - height  # above the shoreline, or still in the water for a short post
        width = rng.uniform(0.6, 2.0) if reeds else rng.uniform(1.5, 0.02 * W + 2)
        lean = rng.normal(0, 0.15 if reeds else 0.03) * height
        c = land[int(rng.integers(len(land)))].astype(np.float32) * rng.uniform(0.3, 0.9)
        tmp = np.zeros((H, W), np.uint8)
        cv2.line(tmp, (int(round(x)), int(round(foot))), (int(round(x + lean)), int(round(head))), 1,
                 max(1, int(round(width))), lineType=cv2.LINE_8)
        on = tmp > 0
        img[on] = np.clip(c + rng.normal(0, 8, 3), 0, 255).astype(np.uint8)
        label[on & (label != IGNORE)] = 0
    return img, label


def _paste_foreground(img, label, shore, src, rng, src_water=None):
    """Dry ground between the camera and the water (every other composite has water from its
    shoreline down to the frame's bottom, so without these the network calls pier boards
    (BytheWater, ColdRipple), a pebble beach (EveningGlow) or a beach's sand water).
    Either a bank across the bottom (beach, meadow, shingle: a second, nearer shoreline) or a
    pier (a trapezoid from the bottom edge narrowing towards the far shore, often planked).
    Its texture is the lower part of another photo (mostly ground) seen in perspective, now and
    then defocused (a near foreground out of the depth of field) or made flat and grey like
    weathered boards; labelled not-water. Nothing of it is mirrored: it stands in front.
    src_water (the teacher's P(water) on src, uint8): the strip must be dry by it (under 2% of
    its pixels at P >= 0.1), else there is no foreground: a photo's own lake pasted as "dry
    ground" teaches the network to call real water in front of the camera dry."""
    img, label = img.copy(), label.copy()
    H, W = label.shape
    sh, sw = src.shape[:2]
    # The texture: a strip from the lower half of the source photo, stretched onto a ground
    # plane seen from above it (the strip's far edge narrow, its near edge the full width).
    y0 = int(rng.uniform(0.45, 0.8) * sh)
    y1 = min(sh, y0 + max(8, int(rng.uniform(0.15, 0.5) * sh)))
    if src_water is not None:
        wet = cv2.resize(np.ascontiguousarray(src_water), (sw, sh), interpolation=cv2.INTER_LINEAR)[y0:y1] >= 26
        if wet.mean() > 0.02:
            return img, label
    tex = src[y0:y1].astype(np.float32)
    planks = rng.random() < 0.4
    if planks:  # boards: grey-brown, with dark gaps along the strip (they converge in perspective)
        g = tex.mean(2, keepdims=True)
        tint = np.array([rng.uniform(0.8, 1.2), rng.uniform(0.75, 1.05), rng.uniform(0.55, 0.95)], np.float32)
        tex = (0.4 * tex + 0.6 * g) * tint
        n = int(rng.integers(4, 16))
        xs = np.sort(rng.uniform(0, tex.shape[1], n)).astype(int)
        for x in xs:
            tex[:, max(0, x - 1) : x + 2] *= rng.uniform(0.15, 0.5)
    tex = np.clip(tex * rng.uniform(0.6, 1.3), 0, 255).astype(np.uint8)
    th, tw = tex.shape[:2]
    rows = np.arange(H)[:, None]
    cols = np.arange(W)[None, :]
    water = label == 1
    if rng.random() < 0.65:  # a bank: its top edge a second shoreline below the first
        x = np.linspace(0, 1, W)
        t = rng.uniform(0.25, 0.8)
        edge = shore + t * (H - shore) + rng.uniform(-0.1, 0.1) * H * (x - 0.5)
        for _ in range(rng.integers(1, 4)):
            f = rng.uniform(0.5, 5)
            edge = edge + rng.uniform(0, 0.04) * H / math.sqrt(f) * np.sin(2 * math.pi * f * x + rng.uniform(0, 6.3))
        edge = np.clip(edge + np.cumsum(rng.normal(0, 0.3, W)), shore + 0.08 * (H - shore), H - 2)
        region = rows >= edge[None, :]
        top = float(edge.min())
        dst = np.float32([[0, top], [W - 1, top], [W - 1 + 0.5 * W, H - 1], [-0.5 * W, H - 1]])
    else:  # a pier: from the bottom edge towards a point on the water
        vx = rng.uniform(0.2, 0.8) * W
        far = float(shore[int(np.clip(vx, 0, W - 1))])
        vy = far + rng.uniform(0.05, 0.6) * (H - far)
        half_far = rng.uniform(0.005, 0.08) * W
        cx = vx + rng.uniform(-0.4, 0.4) * W
        half_near = rng.uniform(0.25, 1.2) * W
        u = np.clip((rows - vy) / max(1.0, H - 1 - vy), 0, 1)
        centre = vx + (cx - vx) * u
        half = half_far + (half_near - half_far) * u
        region = (rows >= vy) & (np.abs(cols - centre) <= half)
        dst = np.float32([[vx - half_far, vy], [vx + half_far, vy], [cx + half_near, H - 1], [cx - half_near, H - 1]])
    region &= water | (label == IGNORE)
    if region.sum() < 0.02 * H * W or (water & ~region).sum() < 0.03 * H * W:
        return img, label
    srcq = np.float32([[0, 0], [tw - 1, 0], [tw - 1, th - 1], [0, th - 1]])
    warped = cv2.warpPerspective(tex, cv2.getPerspectiveTransform(srcq, dst), (W, H), flags=cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_REFLECT)
    if rng.random() < 0.35:  # defocused near ground
        k = int(rng.integers(1, 4)) * 2 + 1
        warped = cv2.GaussianBlur(warped, (k, k), 0)
    # A soft edge of one pixel, so the seam is not a hard aliasing line.
    a = cv2.GaussianBlur(region.astype(np.float32), (3, 3), 0)[..., None]
    img = np.clip(img.astype(np.float32) * (1 - a) + warped.astype(np.float32) * a + 0.5, 0, 255).astype(np.uint8)
    label[region] = 0
    return img, label


def _paste_objects(img, label, src, rng):
    """Foreground objects on the water (boats, rocks, people stand in): elliptical pieces
    of another photo, labelled not-water."""
    img, label = img.copy(), label.copy()
    H, W = label.shape
    ys, xs = np.nonzero(label)
    if len(ys) == 0:
        return img, label
    for _ in range(rng.integers(1, 4)):
        k = rng.integers(len(ys))
        cy, cx = ys[k], xs[k]
        ry, rx = rng.uniform(0.02, 0.12) * H, rng.uniform(0.03, 0.2) * W
        sh, sw = src.shape[:2]
        oy, ox = rng.integers(0, max(1, sh - 2 * int(ry) - 2)), rng.integers(0, max(1, sw - 2 * int(rx) - 2))
        yy, xx = np.ogrid[:H, :W]
        e = ((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2 <= 1
        if rng.random() < 0.5:
            e &= yy <= cy + ry * rng.uniform(0.2, 0.8)  # flat bottom, like a hull on the water
        py, px = np.nonzero(e)
        sy = np.clip(py - cy + int(ry) + oy, 0, sh - 1)
        sx = np.clip(px - cx + int(rx) + ox, 0, sw - 1)
        img[py, px] = src[sy, sx]
        label[py, px] = 0
    return img, label
