"""Solving the 15 linear colour numbers (water colour and SH) given the geometry (DESIGN.md).

For a fixed geometry the shading is C = (0.8 T + 0.2 Y.s) (F + (1 - F) o) (the weights:
render.shading.REFLECT_TEXTURE_WEIGHT, REFLECT_SH_WEIGHT), per colour channel
bilinear in the water colour o and the SH coefficients s. The wave realisation of a candidate
differs from the photo's, so pixels are not matched one by one: both sides are reduced to
alpha-weighted means over a grid of blocks, where the model's block mean is exactly bilinear in
(o, s) through block means of T F, T (1 - F), F Y and (1 - F) Y. Alternating bounded linear
least squares (o for fixed s, then s for fixed o) converges in a few sweeps, per channel.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..params import SPEC_BY_NAME, Params
from ..render.layout import COMP_ALPHA, COMP_FRESNEL, COMP_SH, COMP_TEX, N_SH
from ..render.shading import REFLECT_SH_WEIGHT as SW
from ..render.shading import REFLECT_TEXTURE_WEIGHT as TW

#: The block sums read the texture and SH channels as one run (the layout puts them first).
_N_TY = COMP_SH + N_SH
assert COMP_TEX == 0 and COMP_SH == 3

__all__ = ["ColorStats", "color_stats", "color_stats_batch", "solve_colors"]

_SH_ROWS = ("sh0", "sh1z", "sh1x", "sh1y")


class ColorStats:
    """Block statistics of one frame's components: everything the colour solve needs."""

    def __init__(self, tf, t1f, fy, f1y, target, weight):
        self.tf, self.t1f, self.fy, self.f1y = tf, t1f, fy, f1y  # (n, 3), (n, 3), (n, 4), (n, 4)
        self.target = target  # (n, 3) block means of the photo
        self.weight = weight  # (n,) sum of alpha per block


def _block_mean(x: np.ndarray, w: np.ndarray, blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """x (h, w, k), w (h, w) -> (blocks^2, k) weighted means and (blocks^2,) weight sums."""
    h, wd = w.shape
    if h % blocks == 0 and wd % blocks == 0:
        bh, bw = h // blocks, wd // blocks
        sw = w.reshape(blocks, bh, blocks, bw).sum((1, 3)).reshape(-1)
        sx = (x * w[..., None]).reshape(blocks, bh, blocks, bw, -1).sum((1, 3)).reshape(-1, x.shape[-1])
    else:
        ys = np.linspace(0, h, blocks + 1).astype(int)[:-1]
        xs = np.linspace(0, wd, blocks + 1).astype(int)[:-1]
        sw = np.add.reduceat(np.add.reduceat(w, ys, 0), xs, 1).reshape(-1)
        sx = np.add.reduceat(np.add.reduceat(x * w[..., None], ys, 0), xs, 1).reshape(-1, x.shape[-1])
    return sx / np.maximum(sw, 1e-9)[:, None], sw


def _bounded_lstsq(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """min |a x - b| with lo <= x <= hi for a few unknowns: active set, variables clamped one at a time."""
    n = a.shape[1]
    free = np.ones(n, bool)
    x = np.zeros(n)
    for _ in range(2 * n + 1):
        fixed_part = a[:, ~free] @ x[~free]
        x_free = np.linalg.lstsq(a[:, free], b - fixed_part, rcond=None)[0] if free.any() else np.zeros(0)
        xf = x.copy()
        xf[free] = x_free
        viol = free & ((xf < lo - 1e-12) | (xf > hi + 1e-12))
        if not viol.any():
            x = xf
            # release clamped variables whose gradient points back inside
            g = a.T @ (a @ x - b)
            back = ~free & (((x <= lo) & (g < 0)) | ((x >= hi) & (g > 0)))
            if not back.any():
                return x
            free |= back
            continue
        # clamp the worst violator
        over = np.where(viol, np.maximum(lo - xf, xf - hi), -np.inf)
        j = int(np.argmax(over))
        x = np.where(free, np.clip(xf, lo, hi), x)
        x[j] = np.clip(xf[j], lo[j], hi[j])
        free[j] = False
    return np.clip(x, lo, hi)


def color_stats(comp, target: np.ndarray | None = None, *, blocks: int = 8) -> ColorStats:
    """From :class:`stillwave.render.Components`; ``target`` (h, w, 3) float in [0, 1], default comp.photo."""
    p = comp.photo if target is None else target
    h, w = comp.alpha.shape
    if h % blocks == 0 and w % blocks == 0:
        # the kernel's layout (layout.COMP_*), so one implementation (color_stats_batch) serves both
        packed = np.concatenate([comp.tex, comp.sh_basis, comp.fresnel[..., None], comp.alpha[..., None], comp.photo], -1)
        return color_stats_batch(np.ascontiguousarray(packed, dtype=np.float32)[None], p, blocks=blocks)[0]
    return _color_stats_general(comp, p, blocks)


def _color_stats_general(comp, p: np.ndarray, blocks: int) -> ColorStats:
    """color_stats for any size (blocks of unequal sizes), in numpy: the reference."""
    f = comp.fresnel[..., None]
    t = comp.tex
    y = comp.sh_basis
    stacked = np.concatenate([t * f, t * (1 - f), y * f, y * (1 - f), p], axis=-1)
    m, w = _block_mean(stacked, comp.alpha, blocks)
    m, w = m.astype(np.float64), w.astype(np.float64)
    return ColorStats(m[:, 0:3], m[:, 3:6], m[:, 6:10], m[:, 10:14], m[:, 14:17], w)


@nb.njit(cache=True, parallel=True, fastmath=True)
def _block_sums_batch(comps, target, blocks, out):
    """out (B, blocks^2, 18) float64: per block, sum a; sum a F (T, Y); sum a (T, Y, target).

    comps (B, h, w, N_COMPONENTS) float32 in the kernel's layout (layout.COMP_*)."""
    nb_, h, w = comps.shape[0], comps.shape[1], comps.shape[2]
    bh = h // blocks
    bw = w // blocks
    for it in nb.prange(nb_ * blocks):
        b = it // blocks
        by = it - b * blocks
        for bx in range(blocks):
            acc = np.zeros(18)
            for y in range(by * bh, (by + 1) * bh):
                for x in range(bx * bw, (bx + 1) * bw):
                    al = np.float64(comps[b, y, x, COMP_ALPHA])
                    if al == 0.0:
                        continue
                    af = al * comps[b, y, x, COMP_FRESNEL]
                    acc[0] += al
                    for k in range(_N_TY):
                        v = np.float64(comps[b, y, x, k])
                        acc[1 + k] += af * v
                        acc[8 + k] += al * v
                    for k in range(3):
                        acc[15 + k] += al * target[y, x, k]
            out[b, by * blocks + bx, :] = acc


def color_stats_batch(comps: np.ndarray, target: np.ndarray, *, blocks: int = 8) -> list[ColorStats]:
    """color_stats of every frame of a (B, h, w, N_COMPONENTS) components array (render_components_batch's
    layout) against one target (h, w, 3) in [0, 1]; h and w divisible by ``blocks``. One
    parallel pass in float64, instead of numpy block sums per frame."""
    nb_, h, w = comps.shape[:3]
    if h % blocks or w % blocks:
        raise ValueError(f"color_stats_batch needs sizes divisible by {blocks}, got {w}x{h}")
    out = np.empty((nb_, blocks * blocks, 18))
    _block_sums_batch(comps, np.ascontiguousarray(target, dtype=np.float32), blocks, out)
    res = []
    for o in out:
        sw = o[:, 0]
        d = np.maximum(sw, 1e-9)[:, None]
        tf, fy = o[:, 1:4] / d, o[:, 4:8] / d
        res.append(ColorStats(tf, o[:, 8:11] / d - tf, fy, o[:, 11:15] / d - fy, o[:, 15:18] / d, sw))
    return res


@nb.njit(cache=True)
def _bounded_lstsq_nb(a, b, lo, hi):
    """_bounded_lstsq compiled (same steps, same LAPACK solver and cut-off as numpy's lstsq)."""
    m, n = a.shape
    free = np.ones(n, dtype=np.bool_)
    x = np.zeros(n)
    for _ in range(2 * n + 1):
        nf = 0
        fixed = np.zeros(m)
        for j in range(n):
            if free[j]:
                nf += 1
            else:
                fixed += a[:, j] * x[j]
        xf = x.copy()
        if nf > 0:
            af = np.empty((m, nf))
            k = 0
            for j in range(n):
                if free[j]:
                    af[:, k] = a[:, j]
                    k += 1
            sol = np.linalg.lstsq(af, b - fixed, rcond=np.finfo(np.float64).eps * max(m, nf))[0]
            k = 0
            for j in range(n):
                if free[j]:
                    xf[j] = sol[k]
                    k += 1
        viol = free & ((xf < lo - 1e-12) | (xf > hi + 1e-12))
        if not viol.any():
            x = xf
            g = np.dot(np.ascontiguousarray(a.T), np.dot(a, x) - b)
            back = ~free & (((x <= lo) & (g < 0)) | ((x >= hi) & (g > 0)))
            if not back.any():
                return x
            free |= back
            continue
        j = 0
        best = -np.inf
        for q in range(n):
            if viol[q]:
                o = max(lo[q] - xf[q], xf[q] - hi[q])
                if o > best:
                    best = o
                    j = q
        for q in range(n):
            if free[q]:
                x[q] = min(max(xf[q], lo[q]), hi[q])
        x[j] = min(max(xf[j], lo[j]), hi[j])
        free[j] = False
    return np.minimum(np.maximum(x, lo), hi)


@nb.njit(cache=True)
def _solve_colors_nb(tf, t1f, fy, f1y, tgt, sw, oc, sh, sh0, lo, hi, olo, ohi, sweeps, ridge):
    """The alternating solve of solve_colors, compiled; updates oc (3,) and sh (4, 3) in place."""
    nblk = tf.shape[0]
    eye = np.eye(4)
    for _ in range(sweeps):
        for c in range(3):
            a = np.empty((nblk + 4, 4))
            b = np.empty(nblk + 4)
            for r in range(nblk):
                for q in range(4):
                    a[r, q] = SW * (fy[r, q] + oc[c] * f1y[r, q]) * sw[r]
                b[r] = (tgt[r, c] - TW * (tf[r, c] + oc[c] * t1f[r, c])) * sw[r]
            ss = 0.0
            for q in range(4):
                col = 0.0
                for r in range(nblk):
                    col += a[r, q] * a[r, q]
                ss += col
            mu = np.sqrt(ridge * (ss / 4.0))
            for q in range(4):
                for q2 in range(4):
                    a[nblk + q, q2] = mu * eye[q, q2]
                b[nblk + q] = mu * sh0[q, c]
            shc = _bounded_lstsq_nb(a, b, lo, hi)
            for q in range(4):
                sh[q, c] = shc[q]
            num = 0.0
            den = 0.0
            for r in range(nblk):
                r0 = TW * tf[r, c]
                r1 = TW * t1f[r, c]
                for q in range(4):
                    r0 += SW * fy[r, q] * sh[q, c]
                    r1 += SW * f1y[r, q] * sh[q, c]
                den += (sw[r] * r1) ** 2
                num += sw[r] ** 2 * r1 * (tgt[r, c] - r0)
            if den > 1e-12:
                oc[c] = min(max(num / den, olo), ohi)


def _bounds():
    oc = (SPEC_BY_NAME["oc_r"].lo, SPEC_BY_NAME["oc_r"].hi)
    sh = [(SPEC_BY_NAME[f"{r}_r"].lo, SPEC_BY_NAME[f"{r}_r"].hi) for r in _SH_ROWS]
    return oc, sh


def solve_colors(stats: ColorStats, base: Params, *, sweeps: int = 6, ridge: float = 1e-2, compiled: bool = True) -> Params:
    """``base`` with its water colour and SH replaced by the least-squares solution for ``stats``.

    Y00, Y1(z) and Y1(y) vary alike over a view of water (the reflected rays all point a little
    above the horizon), so the SH part is ill-conditioned; ``ridge`` (relative to the data's
    scale) pulls the SH coefficients weakly towards ``base``'s instead of to the box's corners.
    ``compiled``: the numba transliteration (default, about 8x less time per set); False runs the
    numpy reference it is tested against.
    """
    ok = stats.weight > 1e-6 * max(stats.weight.max(), 1e-12)
    if ok.sum() < 2:
        return base
    sw = np.sqrt(stats.weight[ok] / stats.weight[ok].sum())
    tf, t1f, fy, f1y, tgt = stats.tf[ok], stats.t1f[ok], stats.fy[ok], stats.f1y[ok], stats.target[ok]
    (olo, ohi), shb = _bounds()
    lo = np.array([b[0] for b in shb])
    hi = np.array([b[1] for b in shb])
    oc = base.water_color.copy()
    sh = base.sh.copy()
    sh0 = base.sh
    if compiled:
        c = np.ascontiguousarray
        _solve_colors_nb(c(tf), c(t1f), c(fy), c(f1y), c(tgt), c(sw), oc, sh, c(sh0, dtype=np.float64),
                         lo.astype(np.float64), hi.astype(np.float64), float(olo), float(ohi), int(sweeps), float(ridge))
        return base.with_colors(oc, sh)
    for _ in range(sweeps):
        for c in range(3):
            # s for fixed o:   m = 0.8 (tf + o t1f) + 0.2 (fy + o f1y) . s
            a = SW * (fy + oc[c] * f1y) * sw[:, None]
            b = (tgt[:, c] - TW * (tf[:, c] + oc[c] * t1f[:, c])) * sw
            mu = np.sqrt(ridge * float(np.mean(np.sum(a * a, 0))))
            a = np.vstack([a, mu * np.eye(4)])
            b = np.concatenate([b, mu * sh0[:, c]])
            sh[:, c] = _bounded_lstsq(a, b, lo, hi)
            # o for fixed s:   m = [0.8 tf + 0.2 fy.s] + o [0.8 t1f + 0.2 f1y.s]
            r0 = TW * tf[:, c] + SW * fy @ sh[:, c]
            r1 = TW * t1f[:, c] + SW * f1y @ sh[:, c]
            den = float(np.sum((sw * r1) ** 2))
            if den > 1e-12:
                oc[c] = float(np.clip(np.sum(sw**2 * r1 * (tgt[:, c] - r0)) / den, olo, ohi))
    return base.with_colors(oc, sh)
