"""The per-pixel water kernel: surface intersection, image-based reflection, shading, composite.

Paper §5, "Image-based reflection", steps 1-4: the reflected ray's screen-space projection is
marched; every non-water pixel it crosses is a candidate wall proxy standing on the water
boundary below it; the 3-D ray's point at that wall is checked against the mask (is the wall
tall enough?); the first valid collision is looked up in the reflection texture under the
flat-mirror assumption; a ray that misses every wall takes the closest texel.
One numba kernel serves both workloads: many 256x256 candidates per call (prange over all rows
of all frames) and single full-resolution video frames.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

SH_C0 = 0.28209479177387814  # 1 / sqrt(4 pi)
SH_C1 = 0.4886025119029199  # sqrt(3 / (4 pi))
WATER_IOR = 1.333
SCHLICK_F0 = 0.02
REFLECT_TEXTURE_WEIGHT = 0.8  # R = 0.8 T + 0.2 SH(r)  (DESIGN.md)
MAX_DISTANCE = 20000.0  # metres; farther water is left to the photo
MIN_REFLECT_FRACTION = 0.25
HORIZON_FADE = 2e-3  # rays within this |d.y| of the horizon fade the water layer out
FAR_WALL = 1e5
INTERSECT_STEPS = 2  # fixed-point steps inverting the horizontal displacement
N_COMPONENTS = 12  # T(3), SH basis(4), F, alpha, photo(3)

FRESNEL_MODES = {"dielectric": 0, "schlick": 1}


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def _bilinear5(data, off, n, patch, x, z):
    cell = patch / n
    fx = x / cell - 0.5
    fz = z / cell - 0.5
    x0 = math.floor(fx)
    z0 = math.floor(fz)
    tx = fx - x0
    tz = fz - z0
    msk = n - 1  # n is a power of two: wrapping is a bit mask (two's complement handles negatives)
    ix0 = int(x0) & msk
    iz0 = int(z0) & msk
    ix1 = (ix0 + 1) & msk
    iz1 = (iz0 + 1) & msk
    w00 = (1.0 - tx) * (1.0 - tz)
    w10 = tx * (1.0 - tz)
    w01 = (1.0 - tx) * tz
    w11 = tx * tz
    a = off + (iz0 * n + ix0) * 5
    b = off + (iz0 * n + ix1) * 5
    c = off + (iz1 * n + ix0) * 5
    d = off + (iz1 * n + ix1) * 5
    f0 = w00 * data[a] + w10 * data[b] + w01 * data[c] + w11 * data[d]
    f1 = w00 * data[a + 1] + w10 * data[b + 1] + w01 * data[c + 1] + w11 * data[d + 1]
    f2 = w00 * data[a + 2] + w10 * data[b + 2] + w01 * data[c + 2] + w11 * data[d + 2]
    f3 = w00 * data[a + 3] + w10 * data[b + 3] + w01 * data[c + 3] + w11 * data[d + 3]
    f4 = w00 * data[a + 4] + w10 * data[b + 4] + w01 * data[c + 4] + w11 * data[d + 4]
    return f0, f1, f2, f3, f4


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def _sample_surface(data, offsets, nlev, grid, patch, x, z, lod):
    """Trilinear (mip) sample of (Dx, eta, Dz, sx, sz) at plane point (x, z), level of detail lod."""
    if lod <= 0.0:
        return _bilinear5(data, offsets[0], grid, patch, x, z)
    top = nlev - 1
    if lod >= top:
        return _bilinear5(data, offsets[top], 1, patch, x, z)
    l0 = int(lod)
    fr = lod - l0
    a0, a1, a2, a3, a4 = _bilinear5(data, offsets[l0], grid >> l0, patch, x, z)
    b0, b1, b2, b3, b4 = _bilinear5(data, offsets[l0 + 1], grid >> (l0 + 1), patch, x, z)
    g = 1.0 - fr
    return g * a0 + fr * b0, g * a1 + fr * b1, g * a2 + fr * b2, g * a3 + fr * b3, g * a4 + fr * b4


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _project(cam, x, y, z):
    """World point -> (u, v, in_front) in normalised image coordinates."""
    ry = y - cam[0]
    cz = x * cam[3] + ry * cam[4] + z * cam[5]
    if cz <= 1e-9:
        return 0.0, 0.0, False
    sx = (x * cam[9] + ry * cam[10] + z * cam[11]) / (cz * cam[1] * cam[2])
    sy = (x * cam[6] + ry * cam[7] + z * cam[8]) / (cz * cam[1])
    return (sx + 1.0) * 0.5, (1.0 - sy) * 0.5, True


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _project_dir(cam, x, y, z):
    """Vanishing point of a direction -> (u, v, in_front)."""
    cz = x * cam[3] + y * cam[4] + z * cam[5]
    if cz <= 1e-9:
        return 0.0, 0.0, False
    sx = (x * cam[9] + y * cam[10] + z * cam[11]) / (cz * cam[1] * cam[2])
    sy = (x * cam[6] + y * cam[7] + z * cam[8]) / (cz * cam[1])
    return (sx + 1.0) * 0.5, (1.0 - sy) * 0.5, True


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _ray(cam, u, v):
    x = 2.0 * u - 1.0
    y = 1.0 - 2.0 * v
    a = x * cam[1] * cam[2]
    b = y * cam[1]
    dx = cam[3] + a * cam[9] + b * cam[6]
    dy = cam[4] + a * cam[10] + b * cam[7]
    dz = cam[5] + a * cam[11] + b * cam[8]
    inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
    return dx * inv, dy * inv, dz * inv


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _clamp01(x):
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def _mask_at(mask, u, v):
    h, w = mask.shape
    ix = int(u * w)
    iy = int(v * h)
    if ix < 0:
        ix = 0
    elif ix >= w:
        ix = w - 1
    if iy < 0:
        iy = 0
    elif iy >= h:
        iy = h - 1
    return mask[iy, ix], iy, ix


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _bilinear_taps(h, w, u, v):
    """Edge-clamped bilinear taps of an (h, w) image at normalised (u, v): x0, y0, x1, y1, tx, ty."""
    fx = min(max(u * w - 0.5, 0.0), w - 1.0)
    fy = min(max(v * h - 0.5, 0.0), h - 1.0)
    x0 = int(fx)
    y0 = int(fy)
    x1 = x0 + 1 if x0 + 1 < w else x0
    y1 = y0 + 1 if y0 + 1 < h else y0
    return x0, y0, x1, y1, fx - x0, fy - y0


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def _rgb_bilinear(img, u, v):
    x0, y0, x1, y1, tx, ty = _bilinear_taps(img.shape[0], img.shape[1], u, v)
    w00 = (1.0 - tx) * (1.0 - ty) * (1.0 / 255.0)
    w10 = tx * (1.0 - ty) * (1.0 / 255.0)
    w01 = (1.0 - tx) * ty * (1.0 / 255.0)
    w11 = tx * ty * (1.0 / 255.0)
    r = w00 * img[y0, x0, 0] + w10 * img[y0, x1, 0] + w01 * img[y1, x0, 0] + w11 * img[y1, x1, 0]
    g = w00 * img[y0, x0, 1] + w10 * img[y0, x1, 1] + w01 * img[y1, x0, 1] + w11 * img[y1, x1, 1]
    b = w00 * img[y0, x0, 2] + w10 * img[y0, x1, 2] + w01 * img[y1, x0, 2] + w11 * img[y1, x1, 2]
    return (r, g, b)


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def _gray_bilinear(img, u, v):
    x0, y0, x1, y1, tx, ty = _bilinear_taps(img.shape[0], img.shape[1], u, v)
    top = img[y0, x0] * (1.0 - tx) + img[y0, x1] * tx
    bot = img[y1, x0] * (1.0 - tx) + img[y1, x1] * tx
    return (top * (1.0 - ty) + bot * ty) * (1.0 / 255.0)


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def fresnel(cos_i, mode):
    """Unpolarised reflectance of water for light arriving at cos_i to the normal."""
    c = _clamp01(cos_i)
    if mode == 1:
        return SCHLICK_F0 + (1.0 - SCHLICK_F0) * (1.0 - c) ** 5
    n = WATER_IOR
    s2 = (1.0 - c * c) / (n * n)
    if s2 >= 1.0:
        return 1.0
    ct = math.sqrt(1.0 - s2)
    rs = (c - n * ct) / (c + n * ct)
    rp = (n * c - ct) / (n * c + ct)
    return 0.5 * (rs * rs + rp * rp)


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def reflect_lookup(cam, mask, bmap, wdist, px, py, pz, rx, ry, rz, steps):
    """Paper §5 steps 1-4: texture coordinate (u, v) of the reflection of ray P + t r, and whether
    a wall was hit (False = closest-texel fallback)."""
    u0, v0, ok0 = _project(cam, px, py, pz)
    if not ok0:
        return 0.5, 0.5, False
    h = cam[0]
    rf = rx * cam[3] + ry * cam[4] + rz * cam[5]
    lim = 1e30
    if rf > 1e-6:
        vu, vv, _ = _project_dir(cam, rx, ry, rz)
        du = vu - u0
        dv = vv - v0
        lim = 1.0
    else:
        eps = 1e-3 * math.sqrt(px * px + (py - h) * (py - h) + pz * pz) + 1e-3
        u2, v2, ok2 = _project(cam, px + eps * rx, py + eps * ry, pz + eps * rz)
        if not ok2:
            return _clamp01(u0), _clamp01(v0), False
        du = u2 - u0
        dv = v2 - v0
        nrm = math.sqrt(du * du + dv * dv)
        if nrm < 1e-12:
            return _clamp01(u0), _clamp01(v0), False
        du /= nrm
        dv /= nrm
    # clip the screen segment s0 + s*(du, dv), s in [0, lim], to the frame
    smax = lim
    if du > 1e-12:
        smax = min(smax, (1.0 - u0) / du)
    elif du < -1e-12:
        smax = min(smax, -u0 / du)
    if dv > 1e-12:
        smax = min(smax, (1.0 - v0) / dv)
    elif dv < -1e-12:
        smax = min(smax, -v0 / dv)
    if smax > 0.0 and smax < 1e29:
        rh2 = rx * rx + rz * rz
        mh, mw = mask.shape
        # length of one step in mask pixels, for skipping open water with the distance map
        step_px = smax / steps * math.sqrt((du * mw) ** 2 + (dv * mh) ** 2)
        k = 0
        while k < steps:
            k += 1
            s = smax * k / steps
            u = u0 + s * du
            v = v0 + s * dv
            m, iy, ix = _mask_at(mask, u, v)
            if m >= 128:
                # every step closer than the nearest non-water pixel is water too: skip them
                # (exactly the uniform march's result, only faster)
                dd = wdist[iy, ix] - 1.5
                if dd > step_px:
                    k += int(dd / step_px) - 1
                continue
            yb = bmap[iy, ix]
            if yb > 2.0 or rh2 < 1e-12:
                continue
            # step 2: the wall proxy stands on the water plane under the boundary below this pixel
            a = (2.0 * u - 1.0) * cam[1] * cam[2]
            b = yb * cam[1]
            wx = cam[3] + a * cam[9] + b * cam[6]
            wy = cam[4] + a * cam[10] + b * cam[7]
            wz = cam[5] + a * cam[11] + b * cam[8]
            if wy < -1e-9:
                tw = h / -wy
                fx = tw * wx
                fz = tw * wz
                if fx * fx + fz * fz > FAR_WALL * FAR_WALL:
                    sc = FAR_WALL / math.sqrt(fx * fx + fz * fz)
                    fx *= sc
                    fz *= sc
            else:
                hn = math.sqrt(wx * wx + wz * wz)
                if hn < 1e-12:
                    continue
                fx = wx / hn * FAR_WALL
                fz = wz / hn * FAR_WALL
            tc = ((fx - px) * rx + (fz - pz) * rz) / rh2
            if tc <= 0.0:
                continue
            cx = px + tc * rx
            cy = py + tc * ry
            cz = pz + tc * rz
            if cy <= 0.0:
                continue
            # step 3: is the wall tall enough? the collision must not project onto water
            cu, cv, okc = _project(cam, cx, cy, cz)
            if not okc:
                continue
            if cv > 1.0:
                continue
            valid = True
            if cv >= 0.0 and cu >= 0.0 and cu <= 1.0:
                mc, _, _ = _mask_at(mask, cu, cv)
                valid = mc < 128
            if valid:
                # step 4: flat-mirror lookup: the mirrored collision point's image position
                mu, mv, okm = _project(cam, cx, -cy, cz)
                if okm:
                    return _clamp01(mu), _clamp01(mv), True
    # no wall: the closest texel to where the mirrored ray goes
    mf = rx * cam[3] - ry * cam[4] + rz * cam[5]
    if mf > 1e-6:
        mu, mv, _ = _project_dir(cam, rx, -ry, rz)
        return _clamp01(mu), _clamp01(mv), False
    return _clamp01(u0), _clamp01(v0), False


@nb.njit(cache=True, parallel=True, error_model="numpy", fastmath=True)
def sample_backdrop(window, photo, mask, out):
    """out (H, W, 4) float32: the photo (RGB in [0, 1]) and the water opacity at each output pixel.

    Camera-independent, so a batch of candidates computes it once."""
    hh, ww = out.shape[0], out.shape[1]
    for j in nb.prange(hh):
        v = window[1] + (j + 0.5) / hh * (window[3] - window[1])
        for i in range(ww):
            u = window[0] + (i + 0.5) / ww * (window[2] - window[0])
            r, g, b = _rgb_bilinear(photo, u, v)
            out[j, i, 0] = r
            out[j, i, 1] = g
            out[j, i, 2] = b
            out[j, i, 3] = _gray_bilinear(mask, u, v)



@nb.njit(cache=True, parallel=True, error_model="numpy", fastmath=True)
def shade_frames(
    cams,  # (B, 12) float64
    pyr,  # (B, total) float32
    offsets,  # (nlev,) int64
    nlev,
    grid,
    patches,  # (B,) float64
    lams,  # (B,) float64
    shc,  # (B, 4, 3) float64
    ocs,  # (B, 3) float64
    window,  # (4,) float64: x0, y0, x1, y1
    mask,  # (Hm, Wm) uint8
    bmap,  # (Hm, Wm) float32
    wdist,  # (Hm, Wm) float32
    tex,  # (Ht, Wt, 3) uint8
    backdrop,  # (H, W, 4) float32 from sample_backdrop: photo RGB and water opacity per output pixel
    steps,
    fresnel_mode,
    lod_bias,
    mode,  # 0: write out_img, 1: write comps
    row_stride,  # coprime with B * H (see row_stride())
    out_img,  # (B, H, W, 3) uint8
    comps,  # (B, H, W, N_COMPONENTS) float32
):
    nb_frames = cams.shape[0]
    hh = backdrop.shape[0]
    ww = backdrop.shape[1]
    wx0 = window[0]
    wy0 = window[1]
    wdx = window[2] - window[0]
    wdy = window[3] - window[1]
    n_rows = nb_frames * hh
    for k in nb.prange(n_rows):
        # prange hands each thread a contiguous range of k; a stride coprime with the row count
        # spreads every range over the whole image, so the threads share sky and water evenly
        row = (k * row_stride) % n_rows
        fi = row // hh
        j = row - fi * hh
        cam = cams[fi]
        h = cam[0]
        data = pyr[fi]
        patch = patches[fi]
        lam = lams[fi]
        cell0 = patch / grid
        # angular size of one output pixel (tangent units), for the footprint
        pix = 2.0 * cam[1] * wdy / hh
        v = wy0 + (j + 0.5) / hh * wdy
        for i in range(ww):
            u = wx0 + (i + 0.5) / ww * wdx
            ph = (backdrop[j, i, 0], backdrop[j, i, 1], backdrop[j, i, 2])
            alpha = backdrop[j, i, 3]
            dx, dy, dz = _ray(cam, u, v)
            t0 = h / -dy if dy < -1e-4 else 1e30
            if alpha <= 0.0 or t0 > MAX_DISTANCE:
                if mode == 0:
                    for c in range(3):
                        out_img[fi, j, i, c] = np.uint8(min(255.0, max(0.0, ph[c] * 255.0 + 0.5)))
                else:
                    for c in range(N_COMPONENTS):
                        comps[fi, j, i, c] = 0.0
                    for c in range(3):
                        comps[fi, j, i, 9 + c] = ph[c]
                continue
            fade = (-dy - 1e-4) / HORIZON_FADE
            if fade < 1.0:
                alpha *= fade
            # footprint -> level of detail (geometric mean of the footprint's two axes)
            foot = t0 * pix / math.sqrt(-dy)
            lod = math.log2(foot / cell0) + lod_bias if foot > cell0 else lod_bias
            # intersect the displaced surface: invert the horizontal displacement
            qx = t0 * dx
            qz = t0 * dz
            pxx = qx
            pzz = qz
            eta = 0.0
            lev = int(lod + 0.5)
            if lev > nlev - 1:
                lev = nlev - 1
            for _ in range(INTERSECT_STEPS):
                s0, s1, s2, s3, s4 = _bilinear5(data, offsets[lev], grid >> lev, patch, pxx, pzz)
                eta = s1
                t = (h - eta) / -dy
                pxx = t * dx - lam * s0
                pzz = t * dz - lam * s2
            s0, s1, s2, s3, s4 = _sample_surface(data, offsets, nlev, grid, patch, pxx, pzz, lod)
            eta = s1
            t = (h - eta) / -dy
            if t <= 0.0:
                t = t0
            sx_ = s3
            sz_ = s4
            px = t * dx
            py = h + t * dy
            pz = t * dz
            inv = 1.0 / math.sqrt(sx_ * sx_ + 1.0 + sz_ * sz_)
            nx = -sx_ * inv
            ny = inv
            nz = -sz_ * inv
            cosi = -(dx * nx + dy * ny + dz * nz)
            if cosi < 0.0:  # a facet facing away (steep slope seen at grazing angle): use its mirror
                cosi = -cosi
            rx = dx + 2.0 * cosi * nx
            ry = dy + 2.0 * cosi * ny
            rz = dz + 2.0 * cosi * nz
            # a steep facet can send the reflection into the water; keep it just above the plane
            # (a fraction of the view ray's own elevation, so a flat mirror is never altered)
            ry_min = MIN_REFLECT_FRACTION * -dy
            if ry < ry_min:
                ry = ry_min
            rn = 1.0 / math.sqrt(rx * rx + ry * ry + rz * rz)
            rx *= rn
            ry *= rn
            rz *= rn
            fr = fresnel(cosi, fresnel_mode)
            tu, tv, _hit = reflect_lookup(cam, mask, bmap, wdist, px, py, pz, rx, ry, rz, steps)
            tcol = _rgb_bilinear(tex, tu, tv)
            b1 = SH_C1 * rz
            b2 = SH_C1 * rx
            b3 = SH_C1 * ry
            if mode == 0:
                for c in range(3):
                    shv = SH_C0 * shc[fi, 0, c] + b1 * shc[fi, 1, c] + b2 * shc[fi, 2, c] + b3 * shc[fi, 3, c]
                    refl = REFLECT_TEXTURE_WEIGHT * tcol[c] + (1.0 - REFLECT_TEXTURE_WEIGHT) * shv
                    col = refl * (fr + (1.0 - fr) * ocs[fi, c])
                    if col < 0.0:
                        col = 0.0
                    elif col > 1.0:
                        col = 1.0
                    o = alpha * col + (1.0 - alpha) * ph[c]
                    out_img[fi, j, i, c] = np.uint8(min(255.0, max(0.0, o * 255.0 + 0.5)))
            else:
                for c in range(3):
                    comps[fi, j, i, c] = tcol[c]
                    comps[fi, j, i, 9 + c] = ph[c]
                comps[fi, j, i, 3] = SH_C0
                comps[fi, j, i, 4] = b1
                comps[fi, j, i, 5] = b2
                comps[fi, j, i, 6] = b3
                comps[fi, j, i, 7] = fr
                comps[fi, j, i, 8] = alpha


def row_stride(n_rows: int) -> int:
    """A stride coprime with n_rows, near n_rows / golden ratio (rows visited evenly spread)."""
    import math as _m

    s = max(1, int(n_rows / 1.618033988749895))
    while _m.gcd(s, n_rows) != 1:
        s += 1
    return s
