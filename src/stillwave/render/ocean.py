"""Tessendorf's FFT ocean surface with choppy displacement, as a filtered field pyramid.

Paper §5 (Tessendorf 2001). For one time t the surface is the sum over the patch's wave
vectors k of h(k, t) = h0(k) e^{i w t} + conj(h0(-k)) e^{-i w t}; heights, choppy horizontal
displacement and the exact normal of the displaced surface come from four complex inverse FFTs
(two real fields packed in each). Angular frequencies are quantised to multiples of 2*pi/T so
the surface at t = T equals the surface at t = 0.

The product is a :class:`SurfacePyramid`: the five fields (Dx, eta, Dz, sx, sz) box-filtered
into a mip pyramid, sampled per pixel at its footprint so distant water is filtered, not aliased.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from functools import lru_cache

import numba as nb
import numpy as np
import scipy.fft

from .layout import FIELD_DX, FIELD_DZ, FIELD_ETA, FIELD_SX, FIELD_SZ, N_FIELDS, pyramid_layout
from .spectrum import SPECTRA, quantised_omega, radial_factors, wind_terms

#: The steepest effective slope kept; folded (overturned) facets are clamped to it.
MAX_SLOPE = 4.0
#: The smallest normal y of the displaced surface kept (folded or nearly vertical facets).
MIN_NORMAL_Y = 0.25


@lru_cache(maxsize=8)
def gaussian_noise(grid: int, seed: int) -> np.ndarray:
    """(grid, grid, 2) float64 standard normals (xi_r, xi_i): the seeded wave phases."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((grid, grid, 2))
    a.setflags(write=False)
    return a


#: Entries of the per-candidate radial tables (amplitude and spreading against |k|).
TABLE_SIZE = 1024


@nb.njit(cache=True)
def _radial_tables(grid, patch, wind, sid, amp, spread):
    """Tabulate S's radial factor A(k) and directional spreading Delta(k) on [0, kmax], with
    S(k, phi) = A(k) * (1 + Delta(k) * cos 2phi) (spectrum.radial_factors). Tabulating against
    |k| costs a thousand radial evaluations per candidate instead of one per grid cell."""
    n = amp.shape[0]
    kmax = math.sqrt(2.0) * math.pi * grid / patch * 1.0001
    amp[0] = 0.0
    spread[0] = 0.0
    terms = wind_terms(wind, sid)  # the wind-only factors once per candidate
    for i in range(1, n):
        a, d = radial_factors(kmax * i / (n - 1), terms, sid)
        amp[i] = a
        spread[i] = d if a > 0.0 else 0.0
    return kmax


@nb.njit(cache=True, inline="always")
def _cell_amplitude(grid, dk, wx, wz, amp, spread, scale, iz, ix):
    """(kx, kz, k, am) of cell (iz, ix): its wave vector and h0's amplitude from the radial
    tables (am = 0 where k = 0). Shared by _spectrum_cell and _static_cell, so the general and
    the tabulated spectra do the same arithmetic."""
    nt = amp.shape[0]
    nz = iz if iz < grid // 2 else iz - grid
    kz = nz * dk
    nx = ix if ix < grid // 2 else ix - grid
    kx = nx * dk
    k = math.sqrt(kx * kx + kz * kz)
    if k == 0.0:
        return kx, kz, k, 0.0
    cosphi = (kx * wx + kz * wz) / k
    fi = k * scale
    i0 = int(fi)
    if i0 >= nt - 1:
        i0 = nt - 2
    tt = fi - i0
    a = amp[i0] * (1.0 - tt) + amp[i0 + 1] * tt
    d = spread[i0] * (1.0 - tt) + spread[i0 + 1] * tt
    s = a * (1.0 + d * (2.0 * cosphi * cosphi - 1.0))
    if s < 0.0:
        s = 0.0
    # S(-k) = S(k) for both spectra (cos^2 and cos 2phi spreading are even)
    return kx, kz, k, math.sqrt(s * 0.5) * dk * 0.7071067811865476


@nb.njit(cache=True, inline="always")
def _pack_cell(hr, hi, kx, kz, ikx, ikz, iz, ix, mz, mx, mirror, out):
    """The four packed values of h = hr + i hi at (iz, ix) and, with ``mirror``, at -k (mz, mx)."""
    # eta, Dx = -i kx/k h, Dz = -i kz/k h, eta_x = i kx h, eta_z = i kz h,
    # Dxx = kx^2/k h, Dzz = kz^2/k h, Dxz = kx kz/k h; packed two real fields per complex
    dxr = ikx * hi
    dxi = -ikx * hr
    dzr = ikz * hi
    dzi = -ikz * hr
    exr = -kx * hi
    exi = kx * hr
    ezr = -kz * hi
    ezi = kz * hr
    fxx = kx * ikx
    fzz = kz * ikz
    fxz = kx * ikz
    out[0, iz, ix] = complex(hr - dxi, hi + dxr)
    out[1, iz, ix] = complex(dzr - exi, dzi + exr)
    out[2, iz, ix] = complex(ezr - fxx * hi, ezi + fxx * hr)
    out[3, iz, ix] = complex(fzz * hr - fxz * hi, fzz * hi + fxz * hr)
    if mirror:
        # at -k: h -> (hr, -hi); ikx, ikz, kx, kz change sign; fxx, fzz, fxz do not
        out[0, mz, mx] = complex(hr + dxi, -hi + dxr)
        out[1, mz, mx] = complex(dzr + exi, -dzi + exr)
        out[2, mz, mx] = complex(ezr + fxx * hi, -ezi + fxx * hr)
        out[3, mz, mx] = complex(fzz * hr + fxz * hi, -fzz * hi + fxz * hr)


@nb.njit(cache=True, inline="always")
def _phase(m, omega0, t, cos_t, sin_t):
    """(cos, sin) of m * omega0 * t: from the per-frame table where m is in it."""
    if m < cos_t.shape[0]:
        return cos_t[m], sin_t[m]
    return math.cos(m * omega0 * t), math.sin(m * omega0 * t)


@nb.njit(cache=True, inline="always")
def _spectrum_cell(xi, grid, dk, wx, wz, sid, omega0, t, amp, spread, scale, cos_t, sin_t, iz, ix, mirror, out):
    """The packed spectra at (iz, ix); with ``mirror`` also at the cell of -k.

    The fields are real, so their spectra are Hermitian: h(-k) = conj(h(k)), and every packed
    value at -k follows from the same h, kx, kz with their signs flipped (exactly: only
    negations). The caller asks for the mirror only where (-k) is another cell of the grid
    whose wave vector is exactly -k (not on the Nyquist row or column)."""
    kx, kz, k, am = _cell_amplitude(grid, dk, wx, wz, amp, spread, scale, iz, ix)
    if k == 0.0:
        for f in range(4):
            out[f, iz, ix] = 0.0
        return
    mz = (grid - iz) % grid
    mx = (grid - ix) % grid
    # omega = m * omega0 with a small integer m: the phase comes from a per-frame table
    m = int(quantised_omega(k, sid, omega0) / omega0 + 0.5)
    c, sn = _phase(m, omega0, t, cos_t, sin_t)
    # h(k, t) = h0(k) e^{iwt} + conj(h0(-k)) e^{-iwt}, h0 = am * (xi_r + i xi_i)
    xr = xi[iz, ix, 0]
    xim = xi[iz, ix, 1]
    yr = xi[mz, mx, 0]
    yim = xi[mz, mx, 1]
    hr = am * ((xr + yr) * c - (xim + yim) * sn)
    hi = am * ((xr - yr) * sn + (xim - yim) * c)
    _pack_cell(hr, hi, kx, kz, kx / k, kz / k, iz, ix, mz, mx, mirror, out)


@nb.njit(cache=True)
def _spectrum_row(xi, grid, patch, wind_dir, sid, omega0, t, amp, spread, kmax, cos_t, sin_t, iz, out):
    """Row iz of the packed spectra (see packed_spectra) and, for 0 < iz < grid / 2, its mirror
    row grid - iz as well (the Hermitian half computed once)."""
    dk = 2.0 * math.pi / patch
    wx = math.cos(wind_dir)
    wz = math.sin(wind_dir)
    scale = (amp.shape[0] - 1) / kmax
    half = grid // 2
    pair = 0 < iz < half
    for ix in range(grid):
        # the Nyquist column's -k is itself modulo the grid, not a negated wave vector
        _spectrum_cell(xi, grid, dk, wx, wz, sid, omega0, t, amp, spread, scale, cos_t, sin_t, iz, ix, pair and ix != half, out)
    if pair:
        _spectrum_cell(xi, grid, dk, wx, wz, sid, omega0, t, amp, spread, scale, cos_t, sin_t, grid - iz, half, False, out)


@nb.njit(cache=True, nogil=True, parallel=True)
def _packed_spectra_batch(xi, grid, patches, winds, wind_dirs, sid, omega0, times, out):
    """out (B, 4, grid, grid) complex64: packed spectra of B wave states, parallel over all rows."""
    b = out.shape[0]
    amps = np.empty((b, TABLE_SIZE))
    spreads = np.empty((b, TABLE_SIZE))
    kmaxs = np.empty(b)
    nph = 64
    cos_t = np.empty((b, nph))
    sin_t = np.empty((b, nph))
    for i in nb.prange(b):
        kmaxs[i] = _radial_tables(grid, patches[i], winds[i], sid, amps[i], spreads[i])
        for m in range(nph):
            # the exact same expression as the fallback, so table and fallback agree bit for bit
            cos_t[i, m] = math.cos(m * omega0 * times[i])
            sin_t[i, m] = math.sin(m * omega0 * times[i])
    rows = grid // 2 + 1  # rows 0 .. grid/2; rows 1 .. grid/2 - 1 also fill their mirrors
    for r in nb.prange(b * rows):
        i = r // rows
        iz = r - i * rows
        _spectrum_row(
            xi, grid, patches[i], wind_dirs[i], sid, omega0, times[i], amps[i], spreads[i], kmaxs[i], cos_t[i], sin_t[i], iz, out[i]
        )


# --- the same spectra for many times of one wave state (a video's frames) ----------------------
# A video renders one wave state (patch, wind, direction) at hundreds of times; everything of
# _spectrum_cell but the phase (cos, sin of m omega0 t) is the same in every frame. These
# kernels compute it once per state (_static_spectrum) and then, per frame, only the phase and
# the packed values (_spectrum_at_time), with the same expressions in the same order as
# _spectrum_cell, so the spectra are bit for bit those of _packed_spectra_batch
# (tests/render/test_physics.py). About a third of a frame's spectrum time.

#: _static_spectrum's cell kinds: not computed here (the mirror of another cell), computed,
#: computed with its mirror at -k, the k = 0 cell (zero).
_CELL_MIRRORED, _CELL_ONE, _CELL_PAIR, _CELL_ZERO = 0, 1, 2, 3
#: Float channels of the static table: am, xr + yr, xim + yim, xr - yr, xim - yim, kx, kz, kx/k, kz/k.
_N_STATIC = 9


@nb.njit(cache=True, inline="always")
def _static_cell(xi, grid, dk, wx, wz, sid, omega0, amp, spread, scale, iz, ix, mirror, kind, mq, st):
    """_spectrum_cell's time-independent part at (iz, ix) -> kind, mq (omega / omega0) and st."""
    kx, kz, k, am = _cell_amplitude(grid, dk, wx, wz, amp, spread, scale, iz, ix)
    if k == 0.0:
        kind[iz, ix] = _CELL_ZERO
        return
    mz = (grid - iz) % grid
    mx = (grid - ix) % grid
    mq[iz, ix] = int(quantised_omega(k, sid, omega0) / omega0 + 0.5)
    xr = xi[iz, ix, 0]
    xim = xi[iz, ix, 1]
    yr = xi[mz, mx, 0]
    yim = xi[mz, mx, 1]
    st[iz, ix, 0] = am
    st[iz, ix, 1] = xr + yr
    st[iz, ix, 2] = xim + yim
    st[iz, ix, 3] = xr - yr
    st[iz, ix, 4] = xim - yim
    st[iz, ix, 5] = kx
    st[iz, ix, 6] = kz
    st[iz, ix, 7] = kx / k
    st[iz, ix, 8] = kz / k
    kind[iz, ix] = _CELL_PAIR if mirror else _CELL_ONE


@nb.njit(cache=True, nogil=True, parallel=True)
def _static_spectrum(xi, grid, patch, wind, wind_dir, sid, omega0, kind, mq, st):
    """The time-independent table of one wave state (rows and mirrors as _spectrum_row)."""
    amp = np.empty(TABLE_SIZE)
    spread = np.empty(TABLE_SIZE)
    kmax = _radial_tables(grid, patch, wind, sid, amp, spread)
    dk = 2.0 * math.pi / patch
    wx = math.cos(wind_dir)
    wz = math.sin(wind_dir)
    scale = (amp.shape[0] - 1) / kmax
    half = grid // 2
    kind[:, :] = _CELL_MIRRORED
    for iz in nb.prange(half + 1):
        pair = 0 < iz < half
        for ix in range(grid):
            _static_cell(xi, grid, dk, wx, wz, sid, omega0, amp, spread, scale, iz, ix, pair and ix != half, kind, mq, st)
        if pair:
            _static_cell(xi, grid, dk, wx, wz, sid, omega0, amp, spread, scale, grid - iz, half, False, kind, mq, st)


@nb.njit(cache=True, nogil=True, parallel=True)
def _spectrum_at_time(grid, omega0, t, kind, mq, st, out):
    """out (4, grid, grid) complex64: the packed spectra of the tabulated state at time t."""
    nph = 64
    cos_t = np.empty(nph)
    sin_t = np.empty(nph)
    for m in range(nph):
        cos_t[m] = math.cos(m * omega0 * t)
        sin_t[m] = math.sin(m * omega0 * t)
    for iz in nb.prange(grid):
        for ix in range(grid):
            kd = kind[iz, ix]
            if kd == _CELL_MIRRORED:
                continue
            if kd == _CELL_ZERO:
                for f in range(4):
                    out[f, iz, ix] = 0.0
                continue
            c, sn = _phase(mq[iz, ix], omega0, t, cos_t, sin_t)
            am = st[iz, ix, 0]
            hr = am * (st[iz, ix, 1] * c - st[iz, ix, 2] * sn)
            hi = am * (st[iz, ix, 3] * sn + st[iz, ix, 4] * c)
            _pack_cell(hr, hi, st[iz, ix, 5], st[iz, ix, 6], st[iz, ix, 7], st[iz, ix, 8], iz, ix,
                       (grid - iz) % grid, (grid - ix) % grid, kd == _CELL_PAIR, out)


class _StaticSpectrum:
    """The last wave state asked for twice in a row by packed_spectra_batch with one state: its
    time-independent table (about 100 bytes per grid cell: 26 MB at grid 512), so the frames
    of a video compute only their phases. One state is kept per thread."""

    def __init__(self) -> None:
        self.local = threading.local()

    def get(self, key, build):
        loc = self.local
        hit = getattr(loc, "table", None)
        if hit is not None and hit[0] == key:
            return hit[1]
        if getattr(loc, "last", None) == key:  # the second call with this state: tabulate it
            loc.table = (key, build())
            loc.last = None
            return loc.table[1]
        loc.last = key
        return None


_STATIC = _StaticSpectrum()


@nb.njit(cache=True)
def _fields_row(sp, lam, grid, iz, out):
    """Level 0, row iz: (Dx, eta, Dz, sx, sz) from the inverse-FFT'd packed fields.

    The normal is that of the displaced surface P(x, z) = (x + lam Dx, eta, z + lam Dz):
    n = dP/dz x dP/dx, stored as effective slopes (sx, sz) with n ~ (-sx, 1, -sz).
    """
    for ix in range(grid):
        a = sp[0, iz, ix]
        b = sp[1, iz, ix]
        c = sp[2, iz, ix]
        d = sp[3, iz, ix]
        eta = a.real
        dx = a.imag
        dz = b.real
        ex = b.imag
        ez = c.real
        dxx = c.imag
        dzz = d.real
        dxz = d.imag
        txx = 1.0 + lam * dxx
        txz = lam * dxz
        tzz = 1.0 + lam * dzz
        # dP/dx = (txx, ex, txz), dP/dz = (txz, ez, tzz); n = dP/dz x dP/dx
        nx = ez * txz - tzz * ex
        ny = tzz * txx - txz * txz
        nzv = txz * ex - ez * txx
        if ny < MIN_NORMAL_Y:  # folded or nearly vertical facet
            ny = MIN_NORMAL_Y
        sx = -nx / ny
        sz = -nzv / ny
        sx = min(max(sx, -MAX_SLOPE), MAX_SLOPE)
        sz = min(max(sz, -MAX_SLOPE), MAX_SLOPE)
        o = (iz * grid + ix) * N_FIELDS
        out[o + FIELD_DX] = dx
        out[o + FIELD_ETA] = eta
        out[o + FIELD_DZ] = dz
        out[o + FIELD_SX] = sx
        out[o + FIELD_SZ] = sz


@nb.njit(cache=True)
def _mips(grid, nlev, offsets, out):
    n = grid
    for lev in range(1, nlev):
        src = offsets[lev - 1]
        dst = offsets[lev]
        m = n // 2
        for iz in range(m):
            r0 = src + (2 * iz) * n * N_FIELDS
            r1 = r0 + n * N_FIELDS
            o = dst + iz * m * N_FIELDS
            for ix in range(m):
                a = 2 * ix * N_FIELDS  # texels 2 ix and 2 ix + 1 of the finer level's rows
                for f in range(N_FIELDS):
                    out[o + ix * N_FIELDS + f] = 0.25 * (
                        out[r0 + a + f] + out[r0 + a + N_FIELDS + f] + out[r1 + a + f] + out[r1 + a + N_FIELDS + f]
                    )
        n = m


@nb.njit(cache=True, nogil=True, parallel=True)
def fields_and_mips_batch(fields, keys, lams, grid, nlev, offsets, out):
    """out (B, total) float32 (layout.pyramid_layout): the pyramid of frame i from the packed
    fields fields[keys[i]] (ocean_fields) with choppiness lams[i]."""
    b = out.shape[0]
    for r in nb.prange(b * grid):
        i = r // grid
        iz = r - i * grid
        _fields_row(fields[keys[i]], lams[i], grid, iz, out[i])
    for i in nb.prange(b):
        _mips(grid, nlev, offsets, out[i])


@dataclass(frozen=True)
class SurfacePyramid:
    """The ocean surface at one time, ready for per-pixel sampling.

    data:    (total,) float32 flat buffer; level l is a (grid>>l, grid>>l, 5) block at offsets[l]
             holding (Dx, eta, Dz, sx, sz) (layout.FIELD_*): displacement (m, without choppiness), height (m),
             effective slopes of the displaced surface (choppiness included).
    offsets: (levels,) int64.
    grid:    texels per side at level 0.
    patch:   patch side in metres.
    choppiness: lambda applied to Dx, Dz when sampling.
    """

    data: np.ndarray
    offsets: np.ndarray
    levels: int
    grid: int
    patch: float
    choppiness: float

    def level0(self) -> np.ndarray:
        """(grid, grid, 5) view of the finest level, array index [iz, ix]."""
        g = self.grid
        return self.data[: g * g * N_FIELDS].reshape(g, g, N_FIELDS)


def packed_spectra(
    grid: int, patch: float, windspeed: float, winddir_deg: float, spectrum: str, seed: int, loop_seconds: float, t: float
) -> np.ndarray:
    """(4, grid, grid) complex64 packed spectra at time t (A = eta + i Dx, B = Dz + i eta_x,
    C = eta_z + i Dxx, D = Dzz + i Dxz; displacement without choppiness)."""
    return packed_spectra_batch(grid, [(patch, windspeed, winddir_deg, t)], spectrum, seed, loop_seconds)[0]


def packed_spectra_batch(
    grid: int, states: "list[tuple[float, float, float, float]]", spectrum: str, seed: int, loop_seconds: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """(B, 4, grid, grid) complex64 for wave states (patch, windspeed, winddir_deg, t); written into
    ``out`` when given (that shape and dtype)."""
    if loop_seconds <= 0:
        raise ValueError("loop_seconds must be positive")
    xi = gaussian_noise(grid, seed)
    st = np.asarray(states, dtype=np.float64).reshape(-1, 4)
    shape = (st.shape[0], 4, grid, grid)
    if out is None:
        out = np.empty(shape, dtype=np.complex64)
    elif out.shape != shape or out.dtype != np.complex64:
        raise ValueError(f"out must be {shape} complex64, got {out.shape} {out.dtype}")
    omega0 = 2.0 * math.pi / loop_seconds
    if st.shape[0] == 1:
        patch, wind, wdir, t = (float(x) for x in st[0])
        sid = SPECTRA[spectrum]

        def build():
            kind = np.empty((grid, grid), dtype=np.int8)
            mq = np.zeros((grid, grid), dtype=np.int64)
            tab = np.empty((grid, grid, _N_STATIC), dtype=np.float64)
            _static_spectrum(xi, grid, patch, wind, float(np.radians(wdir)), sid, omega0, kind, mq, tab)
            return kind, mq, tab

        table = _STATIC.get((grid, patch, wind, wdir, sid, int(seed), float(loop_seconds)), build)
        if table is not None:
            _spectrum_at_time(grid, omega0, t, *table, out[0])
            return out
    _packed_spectra_batch(
        xi, grid, st[:, 0].copy(), st[:, 1].copy(), np.radians(st[:, 2]), SPECTRA[spectrum], omega0, st[:, 3].copy(), out
    )
    return out


def ocean_fields(sp: np.ndarray, workers: int = -1, overwrite: bool = False) -> np.ndarray:
    """Unscaled inverse FFT of the packed spectra: real-space packed fields, same shape
    (``overwrite``: sp may be used as the output buffer)."""
    return scipy.fft.ifft2(sp, axes=(-2, -1), norm="forward", workers=workers, overwrite_x=overwrite)


def build_surface(
    grid: int,
    patch: float,
    windspeed: float,
    winddir_deg: float,
    choppiness: float,
    spectrum: str = "elfouhaily",
    seed: int = 0,
    loop_seconds: float = 8.0,
    t: float = 0.0,
) -> SurfacePyramid:
    sp = packed_spectra(grid, patch, windspeed, winddir_deg, spectrum, seed, loop_seconds, t)
    fields = ocean_fields(sp)
    return surface_from_fields(fields, grid, patch, choppiness)


def surface_from_fields(fields: np.ndarray, grid: int, patch: float, choppiness: float) -> SurfacePyramid:
    nlev, offsets, total = pyramid_layout(grid)
    data = np.empty((1, total), dtype=np.float32)
    fields_and_mips_batch(fields[None], np.zeros(1, np.int64), np.array([float(choppiness)]), grid, nlev, offsets, data)
    return SurfacePyramid(data=data[0], offsets=offsets, levels=nlev, grid=grid, patch=float(patch), choppiness=float(choppiness))


def height_field(
    grid: int, patch: float, windspeed: float, winddir_deg: float, spectrum: str = "elfouhaily", seed: int = 0,
    loop_seconds: float = 8.0, t: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(eta (grid, grid), spectrum coefficients h(k, t) (grid, grid) complex) for the physics tests."""
    sp = packed_spectra(grid, patch, windspeed, winddir_deg, spectrum, seed, loop_seconds, t)
    # eta's spectrum is the Hermitian part of A = eta^ + i Dx^: eta^(k) = (A(k) + conj(A(-k))) / 2
    a = sp[0]
    a_neg = np.conj(np.roll(np.flip(a, (0, 1)), 1, (0, 1)))
    h = 0.5 * (a + a_neg)
    f = ocean_fields(sp[:1])[0]
    return f.real.copy(), h
