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
from typing import NamedTuple

import numba as nb
import numpy as np

from .camera import MARCH_OFFSET, NO_BOUNDARY_LIMIT
from .layout import (
    BACKDROP_ALPHA, CAM_ASPECT, CAM_FX, CAM_FY, CAM_FZ, CAM_HEIGHT, CAM_RX, CAM_RY, CAM_RZ, CAM_SCALE_U, CAM_SCALE_V, CAM_TAN_HALF,
    CAM_UX, CAM_UY, CAM_UZ, COMP_ALPHA, COMP_FRESNEL, COMP_PHOTO, COMP_SH, COMP_TEX, FIELD_DX, FIELD_DZ, FIELD_ETA,
    FIELD_SX, FIELD_SZ, N_COMPONENTS, N_FIELDS, N_SCRATCH, S_ALPHA, S_DX, S_DY, S_DZ, S_FRESNEL, S_INV_DY, S_LOD,
    S_PX, S_PY, S_PZ, S_RX, S_RY, S_RZ, S_TU, S_TV, S_X, S_Z,
    BALL_CB, BALL_CG, BALL_CR, BALL_NX, BALL_NY, BALL_NZ, BALL_R, BALL_X, BALL_Y, BALL_Z, S_BALL_I, S_BALL_T,
    S_REFR_B, S_REFR_G, S_REFR_R, S_REFR_W, N_SCRATCH_BALLS,
)
from .balls import BALL_CAP, BALL_FLOAT, BALL_GORES, BALL_WHITE, UNDERWATER_LENGTH
from .shading import SCHLICK_F0, SH_C0, SH_C1, REFLECT_TEXTURE_WEIGHT, WATER_IOR

MAX_DISTANCE = 20000.0  # metres; farther water is left to the photo
MIN_REFLECT_FRACTION = 0.25
HORIZON_FADE = 2e-3  # rays within this |d.y| of the horizon fade the water layer out
FAR_WALL = 1e5
INTERSECT_STEPS = 2  # fixed-point steps inverting the horizontal displacement

FRESNEL_MODES = {"dielectric": 0, "schlick": 1}


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _bilinear3(data, off, n, icell, x, z, c0, c1, c2):
    """Three of the five fields (channels c0, c1, c2) of the level with n x n texels, each
    1 / icell metres wide: the intersection's fixed-point steps need (Dx, eta, Dz), the shading
    (eta, sx, sz)."""
    fx = x * icell - 0.5
    fz = z * icell - 0.5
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
    a = off + (iz0 * n + ix0) * N_FIELDS
    b = off + (iz0 * n + ix1) * N_FIELDS
    c = off + (iz1 * n + ix0) * N_FIELDS
    d = off + (iz1 * n + ix1) * N_FIELDS
    f0 = w00 * data[a + c0] + w10 * data[b + c0] + w01 * data[c + c0] + w11 * data[d + c0]
    f1 = w00 * data[a + c1] + w10 * data[b + c1] + w01 * data[c + c1] + w11 * data[d + c1]
    f2 = w00 * data[a + c2] + w10 * data[b + c2] + w01 * data[c + c2] + w11 * data[d + c2]
    return f0, f1, f2


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _sample_shading(data, offsets, nlev, grid, icells, x, z, lod):
    """Trilinear (mip) sample of (eta, sx, sz) at plane point (x, z), level of detail lod
    (icells[l]: texels per metre of level l)."""
    if lod <= 0.0:
        return _bilinear3(data, offsets[0], grid, icells[0], x, z, FIELD_ETA, FIELD_SX, FIELD_SZ)
    top = nlev - 1
    if lod >= top:
        return _bilinear3(data, offsets[top], 1, icells[top], x, z, FIELD_ETA, FIELD_SX, FIELD_SZ)
    l0 = int(lod)
    fr = lod - l0
    a0, a1, a2 = _bilinear3(data, offsets[l0], grid >> l0, icells[l0], x, z, FIELD_ETA, FIELD_SX, FIELD_SZ)
    b0, b1, b2 = _bilinear3(data, offsets[l0 + 1], grid >> (l0 + 1), icells[l0 + 1], x, z, FIELD_ETA, FIELD_SX, FIELD_SZ)
    g = 1.0 - fr
    return g * a0 + fr * b0, g * a1 + fr * b1, g * a2 + fr * b2


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _project_dir(cam, x, y, z):
    """Vanishing point of a direction -> (u, v, in_front) in normalised image coordinates."""
    cz = x * cam[CAM_FX] + y * cam[CAM_FY] + z * cam[CAM_FZ]
    if cz <= 1e-9:
        return 0.0, 0.0, False
    # CAM_SCALE_U, CAM_SCALE_V hold 0.5 / (tan_half * aspect), 0.5 / tan_half: one division
    ic = 1.0 / cz
    return 0.5 + (x * cam[CAM_RX] + y * cam[CAM_RY] + z * cam[CAM_RZ]) * ic * cam[CAM_SCALE_U], 0.5 - (x * cam[CAM_UX] + y * cam[CAM_UY] + z * cam[CAM_UZ]) * ic * cam[CAM_SCALE_V], True


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _project(cam, x, y, z):
    """World point -> (u, v, in_front): the direction from the camera at (0, h, 0) to it."""
    return _project_dir(cam, x, y - cam[CAM_HEIGHT], z)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _clamp01(x):
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _map_at(mmap, u, v):
    """Nearest texel of the march map (camera.march_map): > 0 on water."""
    h, w = mmap.shape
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
    return mmap[iy, ix]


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


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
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


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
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
    da = c + n * ct
    db = n * c + ct
    na = (c - n * ct) * db
    nb_ = (n * c - ct) * da
    # rs = na / (da db), rp = nb_ / (da db): one division
    return 0.5 * (na * na + nb_ * nb_) / (da * db) ** 2


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def reflect_lookup(cam, mmap, reach, px, py, pz, rx, ry, rz, steps):
    """Paper §5 steps 1-4: texture coordinate (u, v) of the reflection of ray P + t r, and whether
    a wall was hit (False = closest-texel fallback). reach: no wall foot of this camera is
    farther than this from the camera's foot (wall_reach)."""
    u0, v0, ok0 = _project(cam, px, py, pz)
    if not ok0:
        return 0.5, 0.5, False
    h = cam[CAM_HEIGHT]
    rf = rx * cam[CAM_FX] + ry * cam[CAM_FY] + rz * cam[CAM_FZ]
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
    rh2 = rx * rx + rz * rz
    if smax > 0.0 and smax < 1e29:
        # A wall counts only where the ray meets it ahead (tc > 0) and above the water plane
        # (cy = py + tc ry > 0): tc > tmin. Every foot F lies within reach of the camera's foot,
        # so tc rh2 = (F - P).r_h <= reach |r_h| - P.r_h; where even that bound fails, every wall
        # test of the march would fail: skip to the fallback (the same result, without the
        # march; rays that miss all walls were three quarters of the wall tests)
        if py < 0.0:
            tmin = -py / ry if ry > 0.0 else 1e300
        else:
            tmin = 0.0
        if reach * math.sqrt(rh2) - (px * rx + pz * rz) <= rh2 * tmin:
            smax = -1.0
    if smax > 0.0 and smax < 1e29:
        mh, mw = mmap.shape
        irh2 = 1.0 / rh2 if rh2 >= 1e-12 else 0.0
        # length of one step in mask pixels, for skipping open water with the distance map
        ds = smax / steps
        step_px = ds * math.sqrt((du * mw) ** 2 + (dv * mh) ** 2)
        inv_step_px = 1.0 / step_px if step_px > 0.0 else 0.0
        k = 0
        while k < steps:
            k += 1
            s = ds * k
            u = u0 + s * du
            v = v0 + s * dv
            m = _map_at(mmap, u, v)
            if m > 0.0:
                # water: every step closer than the nearest non-water pixel is water too: skip
                # them (exactly the uniform march's result, only faster)
                dd = m - 1.5
                if dd > step_px:
                    k += int(dd * inv_step_px) - 1
                continue
            yb = -m - MARCH_OFFSET  # the footing of this pixel's wall
            if yb > NO_BOUNDARY_LIMIT or rh2 < 1e-12:
                continue
            # step 2: the wall proxy stands on the water plane under the boundary below this pixel
            a = (2.0 * u - 1.0) * cam[CAM_TAN_HALF] * cam[CAM_ASPECT]
            b = yb * cam[CAM_TAN_HALF]
            wx = cam[CAM_FX] + a * cam[CAM_RX] + b * cam[CAM_UX]
            wy = cam[CAM_FY] + a * cam[CAM_RY] + b * cam[CAM_UY]
            wz = cam[CAM_FZ] + a * cam[CAM_RZ] + b * cam[CAM_UZ]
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
            tc = ((fx - px) * rx + (fz - pz) * rz) * irh2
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
                valid = _map_at(mmap, cu, cv) <= 0.0
            if valid:
                # step 4: flat-mirror lookup: the mirrored collision point's image position
                mu, mv, okm = _project(cam, cx, -cy, cz)
                if okm:
                    return _clamp01(mu), _clamp01(mv), True
    # no wall: the closest texel to where the mirrored ray goes
    mf = rx * cam[CAM_FX] - ry * cam[CAM_FY] + rz * cam[CAM_FZ]
    if mf > 1e-6:
        mu, mv, _ = _project_dir(cam, rx, -ry, rz)
        return _clamp01(mu), _clamp01(mv), False
    return _clamp01(u0), _clamp01(v0), False


# --- objects on the water (render.balls; paper §6, Fig. 9a; viewer/glsl/balls.glsl.js) ---------

@nb.njit(cache=True, error_model="numpy", fastmath=True)
def ball_states(inp, pyr, offsets, grid, patches, lams, out):
    """out (B, K, BALL_SIZE): each ball's state in each frame (layout.BALL_*) from inp (B, K, 6)
    (balls.balls_array: anchor x, z, radius, colour): the centre is the anchor carried by the
    horizontal displacement at the anchor, BALL_FLOAT radii above the height there; the up
    axis is the surface normal there (level 0, bilinear: the viewer's sampleSurface(anchor, 0))."""
    for fi in range(inp.shape[0]):
        data = pyr[fi]
        icell = grid / patches[fi]
        lam = lams[fi]
        for k in range(inp.shape[1]):
            ax = inp[fi, k, 0]
            az = inp[fi, k, 1]
            rad = inp[fi, k, 2]
            ddx, eta, ddz = _bilinear3(data, offsets[0], grid, icell, ax, az, FIELD_DX, FIELD_ETA, FIELD_DZ)
            _, sx, sz = _bilinear3(data, offsets[0], grid, icell, ax, az, FIELD_ETA, FIELD_SX, FIELD_SZ)
            out[fi, k, BALL_X] = ax + lam * ddx
            out[fi, k, BALL_Y] = eta + BALL_FLOAT * rad
            out[fi, k, BALL_Z] = az + lam * ddz
            out[fi, k, BALL_R] = rad
            out[fi, k, BALL_CR] = inp[fi, k, 3]
            out[fi, k, BALL_CG] = inp[fi, k, 4]
            out[fi, k, BALL_CB] = inp[fi, k, 5]
            inv = 1.0 / math.sqrt(sx * sx + 1.0 + sz * sz)
            out[fi, k, BALL_NX] = -sx * inv
            out[fi, k, BALL_NY] = inv
            out[fi, k, BALL_NZ] = -sz * inv


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _hit_balls(balls, ox, oy, oz, dx, dy, dz, tmin):
    """Nearest hit (t > tmin) of the ray o + t d (|d| = 1) with any ball: (t, index), (-1, -1) if none."""
    best = -1.0
    which = -1
    for i in range(balls.shape[0]):
        rad = balls[i, BALL_R]
        if rad <= 0.0:
            continue
        ocx = ox - balls[i, BALL_X]
        ocy = oy - balls[i, BALL_Y]
        ocz = oz - balls[i, BALL_Z]
        bq = ocx * dx + ocy * dy + ocz * dz
        cq = ocx * ocx + ocy * ocy + ocz * ocz - rad * rad
        disc = bq * bq - cq
        if disc < 0.0:
            continue
        sq = math.sqrt(disc)
        t = -bq - sq
        if t <= tmin:
            t = -bq + sq
        if t > tmin and (best < 0.0 or t < best):
            best = t
            which = i
    return best, which


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _ball_shade(balls, i, px, py, pz, sh):
    """The colour (r, g, b) in [0, 1] of ball i at its surface point p: striped albedo in the
    ball's tilted frame times the SH light's Lambertian irradiance / pi at the world normal."""
    rad = balls[i, BALL_R]
    nx = (px - balls[i, BALL_X]) / rad
    ny = (py - balls[i, BALL_Y]) / rad
    nz = (pz - balls[i, BALL_Z]) / rad
    inv = 1.0 / math.sqrt(nx * nx + ny * ny + nz * nz)
    nx *= inv
    ny *= inv
    nz *= inv
    # the ball's frame: the rotation taking its up axis (a, b, c) to +y (Rodrigues, k = up x y)
    a = balls[i, BALL_NX]
    b = balls[i, BALL_NY]
    c = balls[i, BALL_NZ]
    kv = (a * nz - c * nx) / (1.0 + b)
    lx = nx * b - a * ny - c * kv
    ly = ny * b + a * nx + c * nz
    lz = nz * b - c * ny + a * kv
    gore = math.floor((math.atan2(lz, lx) + math.pi) / (2.0 * math.pi) * BALL_GORES)
    white = gore - 2.0 * math.floor(gore * 0.5) > 0.5 or abs(ly) > BALL_CAP
    k1 = (2.0 / 3.0) * SH_C1
    out0 = SH_C0 * sh[0, 0] + k1 * (nz * sh[1, 0] + nx * sh[2, 0] + ny * sh[3, 0])
    out1 = SH_C0 * sh[0, 1] + k1 * (nz * sh[1, 1] + nx * sh[2, 1] + ny * sh[3, 1])
    out2 = SH_C0 * sh[0, 2] + k1 * (nz * sh[1, 2] + nx * sh[2, 2] + ny * sh[3, 2])
    if white:
        out0 *= BALL_WHITE
        out1 *= BALL_WHITE
        out2 *= BALL_WHITE
    else:
        out0 *= balls[i, BALL_CR]
        out1 *= balls[i, BALL_CG]
        out2 *= balls[i, BALL_CB]
    return _clamp01(out0), _clamp01(out1), _clamp01(out2)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _to_u8(x):
    return np.uint8(min(255.0, max(0.0, x * 255.0 + 0.5)))


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath=True)
def wall_reach(cams, footings, map_width, out):
    """out[i]: an upper bound of the distance from camera i's foot to any wall foot its march can
    compute (FAR_WALL where a wall stands at the horizon), from the march map's distinct
    (column, footing) pairs (camera.wall_footings).

    A column's walls are found at any u in [column / W, (column + 1) / W]; across that interval
    the foot moves along a straight segment of the water plane (the central projection of a
    screen segment), so its farthest point is an end, provided the whole segment is below the
    horizon; otherwise the wall may stand at FAR_WALL. Same arithmetic as reflect_lookup."""
    for i in range(cams.shape[0]):
        cam = cams[i]
        h = cam[CAM_HEIGHT]
        best = 0.0
        for k in range(footings.shape[0]):
            b = footings[k, 1] * cam[CAM_TAN_HALF]
            for e in range(2):
                u = (footings[k, 0] + e) / map_width
                a = (2.0 * u - 1.0) * cam[CAM_TAN_HALF] * cam[CAM_ASPECT]
                wx = cam[CAM_FX] + a * cam[CAM_RX] + b * cam[CAM_UX]
                wy = cam[CAM_FY] + a * cam[CAM_RY] + b * cam[CAM_UY]
                wz = cam[CAM_FZ] + a * cam[CAM_RZ] + b * cam[CAM_UZ]
                if wy < -1e-9:
                    tw = h / -wy
                    d = tw * math.sqrt(wx * wx + wz * wz)
                else:
                    d = FAR_WALL
                if d > best:
                    best = d
            if best >= FAR_WALL:
                break
        # margin against rounding (the kernel recomputes each foot in its own order)
        out[i] = min(best, FAR_WALL) * (1.0 + 1e-6) + 1e-6


@nb.njit(cache=True, nogil=True, parallel=True, error_model="numpy", fastmath=True)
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
            out[j, i, BACKDROP_ALPHA] = _gray_bilinear(mask, u, v)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=True)
def _shade_channel(t, y0, y1, y2, y3, s0, s1, s2, s3, fr, oc, alpha, photo):
    """One colour channel of DESIGN.md's shading, composited and rounded to uint8: texture t, SH
    basis y0..y3 at the reflected ray, the channel's SH coefficients s0..s3, Fresnel fr, water
    colour oc, water opacity alpha over the photo's value (the kernel and shade_components)."""
    shv = y0 * s0 + y1 * s1 + y2 * s2 + y3 * s3
    refl = REFLECT_TEXTURE_WEIGHT * t + (1.0 - REFLECT_TEXTURE_WEIGHT) * shv
    col = refl * (fr + (1.0 - fr) * oc)
    if col < 0.0:
        col = 0.0
    elif col > 1.0:
        col = 1.0
    o = alpha * col + (1.0 - alpha) * photo
    return np.uint8(min(255.0, max(0.0, o * 255.0 + 0.5)))


@nb.njit(cache=True, parallel=True, error_model="numpy", fastmath=True)
def shade_components(comps, ocs, shs, out):
    """out (B, h, w, 3) uint8: Components.shade of each frame of comps (B, h, w, N_COMPONENTS)
    with its own water colour ocs[b] (3,) and SH shs[b] (4, 3), rounded as the kernel rounds."""
    nb_, hh, ww = comps.shape[0], comps.shape[1], comps.shape[2]
    for it in nb.prange(nb_ * hh):
        b = it // hh
        j = it - b * hh
        for i in range(ww):
            fr = comps[b, j, i, COMP_FRESNEL]
            al = comps[b, j, i, COMP_ALPHA]
            for c in range(3):
                out[b, j, i, c] = _shade_channel(
                    comps[b, j, i, COMP_TEX + c], comps[b, j, i, COMP_SH], comps[b, j, i, COMP_SH + 1],
                    comps[b, j, i, COMP_SH + 2], comps[b, j, i, COMP_SH + 3],
                    shs[b, 0, c], shs[b, 1, c], shs[b, 2, c], shs[b, 3, c], fr, ocs[b, c], al, comps[b, j, i, COMP_PHOTO + c],
                )


#: Rows per parallel work item (scratch buffers are allocated once per item).
ROWS_PER_ITEM = 4

# The arguments of shade_frames, bundled (numba takes named tuples as they are: unpacking one
# costs nothing). Built by render.frames._prepare / _shade.


class FrameBatch(NamedTuple):
    """Per frame of the batch (B frames)."""

    cams: np.ndarray  #: (B, CAM_SIZE) float64, Camera.packed
    reaches: np.ndarray  #: (B,) float64, wall_reach
    shc: np.ndarray  #: (B, 4, 3) float64 SH coefficients
    ocs: np.ndarray  #: (B, 3) float64 water colours
    balls: np.ndarray  #: (B, K, BALL_SIZE) float64 ball states (ball_states); K = 0: no balls


class Surfaces(NamedTuple):
    """The frames' wave pyramids (layout.pyramid_layout)."""

    pyr: np.ndarray  #: (B, total) float32
    offsets: np.ndarray  #: (nlev,) int64
    nlev: int
    grid: int
    patches: np.ndarray  #: (B,) float64 patch sides (m)
    lams: np.ndarray  #: (B,) float64 choppiness


class SceneArrays(NamedTuple):
    """What every frame shares: the output window and the images."""

    window: np.ndarray  #: (4,) float64: x0, y0, x1, y1
    mmap: np.ndarray  #: (Hm, Wm) float32 march map (camera.march_map)
    tex: np.ndarray  #: (Ht, Wt, 3) uint8 reflection texture
    backdrop: np.ndarray  #: (H, W, 4) float32 from sample_backdrop: photo RGB and water opacity


class ShadeOptions(NamedTuple):
    steps: int  #: reflection march steps
    fresnel_mode: int  #: FRESNEL_MODES
    lod_bias: float
    mode: int  #: 0: write out_img, 1: write comps
    row_stride: int  #: coprime with H (see row_stride())


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def _shade_row(fi, j, frames, surfaces, scene, opts, out_img, comps, sc, act, icells):
    """One output row, in phases over its pixels (paper §5; the steps are those of reflect_lookup).

    Every phase is a loop whose iterations do not depend on each other, so the CPU overlaps the
    long per-pixel dependency chains (divide -> floor -> gather -> ...) of neighbouring pixels
    instead of waiting on each (docs/RENDERER.md, performance). sc's columns: layout.S_*."""
    pyr, offsets, nlev, grid, patches, lams = surfaces
    window, mmap, tex, backdrop = scene
    steps, fresnel_mode, lod_bias, mode, _ = opts
    hh = backdrop.shape[0]
    ww = backdrop.shape[1]
    cam = frames.cams[fi]
    reach = frames.reaches[fi]
    balls = frames.balls[fi]
    # the balls are drawn into frames (mode 0) only: the search's components never hold one
    nball = balls.shape[0] if mode == 0 else 0
    shf = frames.shc[fi]
    h = cam[CAM_HEIGHT]
    data = pyr[fi]
    patch = patches[fi]
    lam = lams[fi]
    cell0 = patch / grid
    # texels per metre of each level: the samplers multiply (no division per sample)
    for lv in range(nlev):
        icells[lv] = (grid >> lv) / patch
    pix = 2.0 * cam[CAM_TAN_HALF] * (window[3] - window[1]) / hh
    v = window[1] + (j + 0.5) / hh * (window[3] - window[1])
    y = 1.0 - 2.0 * v
    b = y * cam[CAM_TAN_HALF]
    # the row's rays share their vertical part
    rdx = cam[CAM_FX] + b * cam[CAM_UX]
    rdy = cam[CAM_FY] + b * cam[CAM_UY]
    rdz = cam[CAM_FZ] + b * cam[CAM_UZ]
    ka = cam[CAM_TAN_HALF] * cam[CAM_ASPECT]
    du = (window[2] - window[0]) / ww
    # phase 1: rays, visibility, footprint; pixels that keep the photo are written now
    n = 0
    for i in range(ww):
        u = window[0] + (i + 0.5) * du
        alpha = backdrop[j, i, BACKDROP_ALPHA]
        a = (2.0 * u - 1.0) * ka
        dx = rdx + a * cam[CAM_RX]
        dy = rdy + a * cam[CAM_RY]
        dz = rdz + a * cam[CAM_RZ]
        inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
        dx *= inv
        dy *= inv
        dz *= inv
        t0 = h / -dy if dy < -1e-4 else 1e30
        tb = -1.0
        bi = -1
        if nball > 0:
            # a ball seen directly, above its water line (the viewer's test)
            tb, bi = _hit_balls(balls, 0.0, h, 0.0, dx, dy, dz, 0.0)
            if tb > 0.0 and h + tb * dy < balls[bi, BALL_Y] - BALL_FLOAT * balls[bi, BALL_R]:
                tb = -1.0
        if alpha <= 0.0 or t0 > MAX_DISTANCE:
            if mode == 0:
                if tb > 0.0:
                    c0, c1, c2 = _ball_shade(balls, bi, tb * dx, h + tb * dy, tb * dz, shf)
                    out_img[fi, j, i, 0] = _to_u8(c0)
                    out_img[fi, j, i, 1] = _to_u8(c1)
                    out_img[fi, j, i, 2] = _to_u8(c2)
                    continue
                for c in range(3):
                    out_img[fi, j, i, c] = np.uint8(min(255.0, max(0.0, backdrop[j, i, c] * 255.0 + 0.5)))
            else:
                for c in range(N_COMPONENTS):
                    comps[fi, j, i, c] = 0.0
                for c in range(3):
                    comps[fi, j, i, COMP_PHOTO + c] = backdrop[j, i, c]
            continue
        fade = (-dy - 1e-4) / HORIZON_FADE
        if fade < 1.0:
            alpha *= fade
        foot = t0 * pix / math.sqrt(-dy)
        lod = math.log2(foot / cell0) + lod_bias if foot > cell0 else lod_bias
        act[n] = i
        sc[n, S_DX] = dx
        sc[n, S_DY] = dy
        sc[n, S_DZ] = dz
        sc[n, S_INV_DY] = -1.0 / dy
        sc[n, S_LOD] = lod
        sc[n, S_ALPHA] = alpha
        sc[n, S_X] = t0 * dx  # current plane point (x, z) of the fixed-point iteration
        sc[n, S_Z] = t0 * dz
        if nball > 0:
            sc[n, S_BALL_T] = tb
            sc[n, S_BALL_I] = bi
        n += 1
    # phase 2: intersect the displaced surface (invert the horizontal displacement)
    top = nlev - 1
    for _ in range(INTERSECT_STEPS):
        for q in range(n):
            lev = int(sc[q, S_LOD] + 0.5)
            if lev > top:
                lev = top
            if lev < 0:
                lev = 0
            s0, s1, s2 = _bilinear3(
                data, offsets[lev], grid >> lev, icells[lev], sc[q, S_X], sc[q, S_Z], FIELD_DX, FIELD_ETA, FIELD_DZ
            )
            t = (h - s1) * sc[q, S_INV_DY]
            sc[q, S_X] = t * sc[q, S_DX] - lam * s0
            sc[q, S_Z] = t * sc[q, S_DZ] - lam * s2
    # phase 3: the surface at the intersection, its normal, the reflected ray, Fresnel
    for q in range(n):
        dx = sc[q, S_DX]
        dy = sc[q, S_DY]
        dz = sc[q, S_DZ]
        s1, s3, s4 = _sample_shading(data, offsets, nlev, grid, icells, sc[q, S_X], sc[q, S_Z], sc[q, S_LOD])
        t = (h - s1) * sc[q, S_INV_DY]
        if t <= 0.0:
            t = h * sc[q, S_INV_DY]
        inv = 1.0 / math.sqrt(s3 * s3 + 1.0 + s4 * s4)
        nx = -s3 * inv
        ny = inv
        nz = -s4 * inv
        cosi = -(dx * nx + dy * ny + dz * nz)
        if nball > 0:
            # the ball in front of the water hides it
            if sc[q, S_BALL_T] >= t:
                sc[q, S_BALL_T] = -1.0
            # and one below the surface is seen through it, tinting the water colour (GLSL's
            # refract(d, n, 1 / WATER_IOR) with the unflipped normal, as the viewer)
            sc[q, S_REFR_W] = 0.0
            eta_r = 1.0 / WATER_IOR
            ndd = -cosi
            kr = 1.0 - eta_r * eta_r * (1.0 - ndd * ndd)
            if kr >= 0.0:
                sk = eta_r * ndd + math.sqrt(kr)
                tx_ = eta_r * dx - sk * nx
                ty_ = eta_r * dy - sk * ny
                tz_ = eta_r * dz - sk * nz
            else:
                tx_ = 0.0
                ty_ = 0.0
                tz_ = 0.0
            ppx = t * dx
            ppy = h + t * dy
            ppz = t * dz
            tu_, ui = _hit_balls(balls, ppx, ppy, ppz, tx_, ty_, tz_, 1e-3)
            if tu_ > 0.0:
                c0, c1, c2 = _ball_shade(balls, ui, ppx + tu_ * tx_, ppy + tu_ * ty_, ppz + tu_ * tz_, shf)
                sc[q, S_REFR_W] = math.exp(-tu_ / UNDERWATER_LENGTH)
                sc[q, S_REFR_R] = c0
                sc[q, S_REFR_G] = c1
                sc[q, S_REFR_B] = c2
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
        sc[q, S_PX] = t * dx  # the surface point P
        sc[q, S_PY] = h + t * dy
        sc[q, S_PZ] = t * dz
        sc[q, S_RX] = rx * rn
        sc[q, S_RY] = ry * rn
        sc[q, S_RZ] = rz * rn
        sc[q, S_FRESNEL] = fresnel(cosi, fresnel_mode)
    # phase 4: the image-based reflection (paper §5): texture coordinates
    for q in range(n):
        if nball > 0:
            # the balls stand before the walls: a reflected ray that meets one needs no march
            tr, ri = _hit_balls(balls, sc[q, S_PX], sc[q, S_PY], sc[q, S_PZ], sc[q, S_RX], sc[q, S_RY], sc[q, S_RZ], 1e-3)
            if tr > 0.0:
                sc[q, S_TU] = -1.0 - ri
                sc[q, S_TV] = tr
                continue
        tu, tv, _hit = reflect_lookup(
            cam, mmap, reach, sc[q, S_PX], sc[q, S_PY], sc[q, S_PZ], sc[q, S_RX], sc[q, S_RY], sc[q, S_RZ], steps
        )
        sc[q, S_TU] = tu
        sc[q, S_TV] = tv
    if nball > 0:
        _shade_balls_phase(fi, j, n, frames, scene, out_img, sc, act, balls, shf, rdx, rdy, rdz, ka, du, h)
        return
    # phase 5: shade and composite
    for q in range(n):
        i = act[q]
        tcol = _rgb_bilinear(tex, sc[q, S_TU], sc[q, S_TV])
        # the real SH basis at r: Y00, Y1 along z, x, y
        b1 = SH_C1 * sc[q, S_RZ]
        b2 = SH_C1 * sc[q, S_RX]
        b3 = SH_C1 * sc[q, S_RY]
        fr = sc[q, S_FRESNEL]
        alpha = sc[q, S_ALPHA]
        if mode == 0:
            for c in range(3):
                out_img[fi, j, i, c] = _shade_channel(
                    tcol[c], SH_C0, b1, b2, b3, frames.shc[fi, 0, c], frames.shc[fi, 1, c], frames.shc[fi, 2, c],
                    frames.shc[fi, 3, c], fr, frames.ocs[fi, c], alpha, backdrop[j, i, c],
                )
        else:
            for c in range(3):
                comps[fi, j, i, COMP_TEX + c] = tcol[c]
                comps[fi, j, i, COMP_PHOTO + c] = backdrop[j, i, c]
            comps[fi, j, i, COMP_SH] = SH_C0
            comps[fi, j, i, COMP_SH + 1] = b1
            comps[fi, j, i, COMP_SH + 2] = b2
            comps[fi, j, i, COMP_SH + 3] = b3
            comps[fi, j, i, COMP_FRESNEL] = fr
            comps[fi, j, i, COMP_ALPHA] = alpha


@nb.njit(cache=True, error_model="numpy", fastmath=True)
def _shade_balls_phase(fi, j, n, frames, scene, out_img, sc, act, balls, sh, rdx, rdy, rdz, ka, du, h):
    """_shade_row's phase 5 for a frame with balls (mode 0): a ball seen directly replaces the
    pixel, one in the reflection replaces R, one seen through the water tints oc (the viewer's
    water.glsl.js)."""
    window, mmap, tex, backdrop = scene
    cam = frames.cams[fi]
    for q in range(n):
        i = act[q]
        bt = sc[q, S_BALL_T]
        if bt > 0.0:
            # the view ray again, as phase 1 computed it
            u = window[0] + (i + 0.5) * du
            a = (2.0 * u - 1.0) * ka
            dx = rdx + a * cam[CAM_RX]
            dy = rdy + a * cam[CAM_RY]
            dz = rdz + a * cam[CAM_RZ]
            inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
            c0, c1, c2 = _ball_shade(balls, int(sc[q, S_BALL_I]), bt * dx * inv, h + bt * dy * inv, bt * dz * inv, sh)
            out_img[fi, j, i, 0] = _to_u8(c0)
            out_img[fi, j, i, 1] = _to_u8(c1)
            out_img[fi, j, i, 2] = _to_u8(c2)
            continue
        fr = sc[q, S_FRESNEL]
        alpha = sc[q, S_ALPHA]
        tu = sc[q, S_TU]
        if tu < 0.0:
            tr = sc[q, S_TV]
            r0, r1, r2 = _ball_shade(balls, int(-1.0 - tu), sc[q, S_PX] + tr * sc[q, S_RX], sc[q, S_PY] + tr * sc[q, S_RY],
                                     sc[q, S_PZ] + tr * sc[q, S_RZ], sh)
        else:
            tcol = _rgb_bilinear(tex, tu, sc[q, S_TV])
            b1 = SH_C1 * sc[q, S_RZ]
            b2 = SH_C1 * sc[q, S_RX]
            b3 = SH_C1 * sc[q, S_RY]
            wt = REFLECT_TEXTURE_WEIGHT
            r0 = wt * tcol[0] + (1.0 - wt) * (SH_C0 * sh[0, 0] + b1 * sh[1, 0] + b2 * sh[2, 0] + b3 * sh[3, 0])
            r1 = wt * tcol[1] + (1.0 - wt) * (SH_C0 * sh[0, 1] + b1 * sh[1, 1] + b2 * sh[2, 1] + b3 * sh[3, 1])
            r2 = wt * tcol[2] + (1.0 - wt) * (SH_C0 * sh[0, 2] + b1 * sh[1, 2] + b2 * sh[2, 2] + b3 * sh[3, 2])
        w = sc[q, S_REFR_W]
        for c in range(3):
            oc = frames.ocs[fi, c]
            if w > 0.0:
                oc = oc + (sc[q, S_REFR_R + c] - oc) * w
            refl = r0 if c == 0 else (r1 if c == 1 else r2)
            col = refl * (fr + (1.0 - fr) * oc)
            if col < 0.0:
                col = 0.0
            elif col > 1.0:
                col = 1.0
            out_img[fi, j, i, c] = _to_u8(alpha * col + (1.0 - alpha) * backdrop[j, i, c])


@nb.njit(cache=True, nogil=True, parallel=True, error_model="numpy", fastmath=True)
def shade_frames(frames, surfaces, scene, opts, out_img, comps):
    """Shade B frames: out_img (B, H, W, 3) uint8 (opts.mode 0) or comps (B, H, W, N_COMPONENTS)
    float32 (mode 1); frames: FrameBatch, surfaces: Surfaces, scene: SceneArrays (H, W: the
    backdrop's), opts: ShadeOptions."""
    nb_frames = frames.cams.shape[0]
    hh = scene.backdrop.shape[0]
    ww = scene.backdrop.shape[1]
    nlev = surfaces.nlev
    stride = opts.row_stride
    n_rows = nb_frames * hh
    n_items = (n_rows + ROWS_PER_ITEM - 1) // ROWS_PER_ITEM
    # the balls' scratch columns only where there are balls (the search's 256-pixel rows keep
    # their 24 KB of scratch in L1)
    ncol = N_SCRATCH_BALLS if frames.balls.shape[1] > 0 and opts.mode == 0 else N_SCRATCH
    for it in nb.prange(n_items):
        sc = np.empty((ww, ncol))
        act = np.empty(ww, dtype=np.int64)
        icells = np.empty(nlev)
        for k in range(it * ROWS_PER_ITEM, min(n_rows, (it + 1) * ROWS_PER_ITEM)):
            # prange hands each thread a contiguous range of items. Rows go frame by frame, so a
            # thread keeps one candidate's wave pyramid in cache for a whole frame (interleaving
            # the frames' rows streamed all B pyramids through the cache on every row); within a
            # frame a stride coprime with its height spreads every range over the whole image, so
            # the threads of a single video frame share its sky and its water
            fi = k // hh
            j = ((k - fi * hh) * stride) % hh
            _shade_row(fi, j, frames, surfaces, scene, opts, out_img, comps, sc, act, icells)


def row_stride(n_rows: int) -> int:
    """A stride coprime with n_rows, near n_rows / golden ratio (rows visited evenly spread)."""
    s = max(1, int(n_rows / 1.618033988749895))
    while math.gcd(s, n_rows) != 1:
        s += 1
    return s
