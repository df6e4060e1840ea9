"""Wave spectra and dispersion for Tessendorf's FFT ocean (paper §5; Tessendorf 2001).

Two directional spectra S(kx, kz) in wavenumber-vector space (m^4, so that the height variance
is the integral of S over dkx dkz):
- ``phillips``: Tessendorf's Phillips spectrum with the Phillips saturation constant.
- ``elfouhaily``: the Elfouhaily et al. 1997 unified directional spectrum, with the constants of
  the authors' demo (KM = 370, CM = 0.23, Omega = 0.84, gamma = 1.7).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

G = 9.81
#: Elfouhaily constants (the demo's, after David Li's WebGL "waves").
KM = 370.0
CM = 0.23
OMEGA_C = 0.84  # inverse wave age: 0.84 = fully developed sea
GAMMA = 1.7
#: Phillips saturation level (Phillips 1958): omnidirectional spectrum ALPHA * k^-3.
PHILLIPS_ALPHA = 0.0081

SPECTRA = {"elfouhaily": 0, "phillips": 1}


@nb.njit(cache=True, fastmath=False)
def dispersion(k: float, spectrum_id: int) -> float:
    """Angular frequency omega(k) in rad/s: deep water, with capillary correction for Elfouhaily."""
    if spectrum_id == 0:
        return math.sqrt(G * k * (1.0 + (k / KM) * (k / KM)))
    return math.sqrt(G * k)


@nb.njit(cache=True)
def elfouhaily_wind_terms(wind: float):
    """The factors of the Elfouhaily spectrum that depend on the wind only: (kp, cp, alpham, am)."""
    kp = G * (OMEGA_C / wind) ** 2
    cp = dispersion(kp, 0) / kp
    z0 = 3.7e-5 * wind * wind / G * (wind / cp) ** 0.9
    ustar = 0.41 * wind / math.log(10.0 / z0)
    if ustar < CM:
        alpham = 0.01 * (1.0 + math.log(ustar / CM))
    else:
        alpham = 0.01 * (1.0 + 3.0 * math.log(ustar / CM))
    am = 0.13 * ustar / CM
    return kp, cp, alpham, am


@nb.njit(cache=True)
def elfouhaily_radial(k: float, kp: float, cp: float, alpham: float, am: float):
    """(A, Delta) with Psi(k, phi) / k = A(k) (1 + Delta(k) cos 2phi), for k > 0."""
    c = dispersion(k, 0) / k
    lpm = math.exp(-1.25 * (kp / k) ** 2)
    sigma = 0.08 * (1.0 + 4.0 * OMEGA_C ** -3.0)
    big_gamma = math.exp(-((math.sqrt(k / kp) - 1.0) ** 2) / (2.0 * sigma * sigma))
    jp = GAMMA ** big_gamma
    fp = lpm * jp * math.exp(-OMEGA_C / math.sqrt(10.0) * (math.sqrt(k / kp) - 1.0))
    alphap = 0.006 * math.sqrt(OMEGA_C)
    bl = 0.5 * alphap * cp / c * fp
    fm = math.exp(-0.25 * (k / KM - 1.0) ** 2)
    bh = 0.5 * alpham * CM / c * fm * lpm
    a0 = math.log(2.0) / 4.0
    delta = math.tanh(a0 + 4.0 * (c / cp) ** 2.5 + am * (CM / c) ** 2.5)
    return (1.0 / (2.0 * math.pi)) * k ** -4.0 * (bl + bh), delta


@nb.njit(cache=True)
def elfouhaily(k: float, cos_phi: float, wind: float) -> float:
    """Elfouhaily et al. 1997 directional spectrum Psi(k, phi) / k, i.e. per dkx dkz."""
    if k <= 0.0:
        return 0.0
    kp, cp, alpham, am = elfouhaily_wind_terms(wind)
    a, delta = elfouhaily_radial(k, kp, cp, alpham, am)
    cos2phi = 2.0 * cos_phi * cos_phi - 1.0
    return max(a * (1.0 + delta * cos2phi), 0.0)


@nb.njit(cache=True)
def phillips(k: float, cos_phi: float, wind: float) -> float:
    """Tessendorf's Phillips spectrum, scaled so the omnidirectional spectrum is ALPHA k^-3."""
    if k <= 0.0:
        return 0.0
    big_l = wind * wind / G
    small_l = big_l / 1000.0
    return (PHILLIPS_ALPHA / math.pi) * k ** -4.0 * math.exp(-1.0 / (k * big_l) ** 2) * cos_phi * cos_phi * math.exp(
        -k * k * small_l * small_l
    )


@nb.njit(cache=True)
def wind_terms(wind: float, spectrum_id: int):
    """The factors of a spectrum that depend on the wind only (a 4-tuple for radial_factors)."""
    if spectrum_id == 0:
        return elfouhaily_wind_terms(wind)
    return wind, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def radial_factors(k: float, terms, spectrum_id: int):
    """(A, Delta) with S(k, phi) = A(k) (1 + Delta(k) cos 2phi), for k > 0 and either spectrum;
    ``terms`` from wind_terms. The renderer tabulates A and Delta against |k|."""
    if spectrum_id == 0:
        return elfouhaily_radial(k, terms[0], terms[1], terms[2], terms[3])
    # Phillips: S = P(k) cos^2 phi = (P(k) / 2) (1 + cos 2phi)
    return 0.5 * phillips(k, 1.0, terms[0]), 1.0


@nb.njit(cache=True)
def spectrum_value(k: float, cos_phi: float, wind: float, spectrum_id: int) -> float:
    if spectrum_id == 0:
        return elfouhaily(k, cos_phi, wind)
    return phillips(k, cos_phi, wind)


@nb.njit(cache=True)
def quantised_omega(k: float, spectrum_id: int, omega0: float) -> float:
    """omega rounded to the nearest positive multiple of omega0 = 2*pi/T: an exact loop of period T.

    The slowest waves (omega < omega0 / 2) are given omega0 rather than frozen."""
    if k <= 0.0:
        return 0.0
    w = dispersion(k, spectrum_id)
    m = math.floor(w / omega0 + 0.5)
    if m < 1.0:
        m = 1.0
    return m * omega0


def wavenumbers(grid: int, patch_size: float) -> np.ndarray:
    """(grid,) wavenumbers in rad/m for FFT index order (0, 1, ..., -1)."""
    return 2.0 * np.pi * np.fft.fftfreq(grid, d=patch_size / grid)


def spectrum_grid(grid: int, patch_size: float, windspeed: float, winddir_deg: float, spectrum: str) -> np.ndarray:
    """(grid, grid) S(kz, kx) on the FFT grid, array index [iz, ix] (for tests and plots)."""
    sid = SPECTRA[spectrum]
    k1 = wavenumbers(grid, patch_size)
    th = math.radians(winddir_deg)
    wx, wz = math.cos(th), math.sin(th)
    out = np.zeros((grid, grid))
    for iz in range(grid):
        for ix in range(grid):
            kx, kz = k1[ix], k1[iz]
            k = math.hypot(kx, kz)
            if k > 0:
                out[iz, ix] = spectrum_value(k, (kx * wx + kz * wz) / k, windspeed, sid)
    return out
