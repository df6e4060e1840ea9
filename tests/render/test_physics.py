"""The physics laws of the ocean (STYLE.md): dispersion, Hermitian symmetry, Parseval, periodic
tiling, the exact time loop, and water's Fresnel reflectance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stillwave.render.kernel import _bilinear3, fresnel
from stillwave.render.ocean import build_surface, height_field
from stillwave.render.spectrum import G, KM, SPECTRA, dispersion, quantised_omega, radial_factors, spectrum_grid, spectrum_value, wind_terms


@pytest.mark.parametrize("spectrum", ["elfouhaily", "phillips"])
def test_dispersion_relation(spectrum):
    """Each Fourier mode oscillates at its (quantised) angular frequency: d2h/dt2 = -w^2 h."""
    grid, patch, T = 32, 200.0, 10000.0
    dt = 1e-2
    hs = [height_field(grid, patch, 8.0, 30.0, spectrum, seed=1, loop_seconds=T, t=1.0 + s * dt)[1] for s in (-1, 0, 1)]
    k1 = 2 * np.pi * np.fft.fftfreq(grid, patch / grid)
    k = np.hypot(k1[None, :], k1[:, None])
    ok = (np.abs(hs[1]) > 1e-6 * np.abs(hs[1]).max()) & (k > 0)
    w2 = -((hs[2] - 2 * hs[1] + hs[0]) / dt**2)[ok] / hs[1][ok]
    expect = G * k[ok] * (1 + (k[ok] / KM) ** 2) if spectrum == "elfouhaily" else G * k[ok]
    np.testing.assert_allclose(w2.real, expect, rtol=2e-2)
    assert np.abs(w2.imag).max() < 1e-2 * expect.max()


def test_frequencies_are_quantised_to_the_loop():
    w0 = 2 * math.pi / 8.0
    for k in (0.01, 0.1, 1.0, 10.0):
        w = quantised_omega(k, 0, w0)
        assert w / w0 == pytest.approx(round(w / w0))
        assert abs(w - dispersion(k, 0)) <= w0 / 2 + 1e-12 or w == w0


@pytest.mark.parametrize("spectrum", ["elfouhaily", "phillips"])
def test_heights_are_real_hermitian(spectrum):
    eta, h = height_field(64, 300.0, 10.0, 45.0, spectrum, seed=3, t=2.0)
    neg = np.conj(np.roll(np.flip(h, (0, 1)), 1, (0, 1)))
    np.testing.assert_allclose(h, neg, atol=1e-7 * np.abs(h).max())
    full = np.fft.ifft2(h, norm="forward")
    assert np.abs(full.imag).max() < 1e-5 * np.abs(full.real).max()


@pytest.mark.parametrize("spectrum", ["elfouhaily", "phillips"])
def test_parseval_energy_equals_spectrum(spectrum):
    grid, patch, wind = 64, 400.0, 9.0
    dk = 2 * np.pi / patch
    # exact identity on one realisation: mean of eta^2 over the patch = sum of |h(k)|^2
    eta, h = height_field(grid, patch, wind, 20.0, spectrum, seed=0, t=0.7)
    assert np.mean(eta.astype(np.float64) ** 2) == pytest.approx(np.sum(np.abs(h) ** 2), rel=1e-3)
    # in expectation over seeds: sum |h|^2 = sum S(k) dk^2 (the variance of the heights)
    total = np.sum(spectrum_grid(grid, patch, wind, 20.0, spectrum)) * dk * dk
    est = np.mean([np.sum(np.abs(height_field(grid, patch, wind, 20.0, spectrum, seed=s, t=0.0)[1]) ** 2) for s in range(40)])
    assert est == pytest.approx(total, rel=0.15)


def test_surface_tiles_periodically():
    s = build_surface(64, 128.0, 7.0, 10.0, 1.2, seed=2)
    for x, z in [(3.3, 7.9), (-20.0, 55.5), (127.0, 0.2)]:
        for ch in [(0, 1, 2), (1, 3, 4)]:  # what the intersection and the shading sample
            a = _bilinear3(s.data, s.offsets[0], 64, 128.0, x, z, *ch)
            b = _bilinear3(s.data, s.offsets[0], 64, 128.0, x + 128.0, z - 256.0, *ch)
            np.testing.assert_allclose(a, b, atol=1e-6)
    lv = s.level0()
    # mip levels are box averages: the coarsest level is the mean of the finest
    top = s.data[s.offsets[-1] : s.offsets[-1] + 5]
    np.testing.assert_allclose(top, lv.reshape(-1, 5).mean(0), atol=1e-4)


def test_time_loop_is_exact():
    a = build_surface(64, 200.0, 8.0, 0.0, 1.0, seed=0, loop_seconds=6.0, t=0.0)
    b = build_surface(64, 200.0, 8.0, 0.0, 1.0, seed=0, loop_seconds=6.0, t=6.0)
    c = build_surface(64, 200.0, 8.0, 0.0, 1.0, seed=0, loop_seconds=6.0, t=3.0)
    scale = np.abs(a.level0()).max()
    assert np.abs(a.level0() - b.level0()).max() < 1e-5 * scale
    assert np.abs(a.level0() - c.level0()).max() > 1e-2 * scale  # it does move in between


def test_fresnel_of_water():
    assert fresnel(1.0, 0) == pytest.approx(((1.333 - 1) / (1.333 + 1)) ** 2, rel=1e-9)
    assert fresnel(1.0, 0) == pytest.approx(0.02, abs=5e-4)
    assert fresnel(1.0, 1) == pytest.approx(0.02)
    assert fresnel(0.0, 0) == pytest.approx(1.0)
    vals = [fresnel(c, 0) for c in np.linspace(0, 1, 50)]
    assert all(a >= b for a, b in zip(vals, vals[1:]))  # more reflective towards grazing


def test_no_wind_heights_scale_with_wind():
    e1 = height_field(64, 400.0, 3.0, 0.0, seed=0)[0].std()
    e2 = height_field(64, 400.0, 12.0, 0.0, seed=0)[0].std()
    assert e2 > 4 * e1


@pytest.mark.parametrize("spectrum", sorted(SPECTRA))
def test_radial_factors_reproduce_the_spectrum(spectrum):
    # the renderer tabulates S(k, phi) = A(k) (1 + Delta(k) cos 2phi); the split must be exact
    sid = SPECTRA[spectrum]
    for wind in (1.5, 7.0, 25.0):
        terms = wind_terms(wind, sid)
        for k in (0.01, 0.3, 2.0, 40.0, 900.0):
            a, d = radial_factors(k, terms, sid)
            for cos_phi in (-1.0, -0.3, 0.0, 0.5, 1.0):
                want = spectrum_value(k, cos_phi, wind, sid)
                got = max(a * (1.0 + d * (2.0 * cos_phi * cos_phi - 1.0)), 0.0)
                assert got == pytest.approx(want, rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("spectrum", ["elfouhaily", "phillips"])
def test_a_videos_tabulated_spectra_are_the_batch_spectra_bit_for_bit(spectrum):
    """The frames of a video (one wave state, many times) take packed_spectra_batch's tabulated
    path (ocean._STATIC: the state's time-independent table, then only the phases): its spectra
    must be exactly those of the general batch kernel, at every time and for long and short loops
    (phases beyond the 64-entry table included)."""
    from stillwave.render import ocean

    for grid, state, loop in ((32, (30.0, 4.0, 0.0), 8.0), (64, (549.8, 15.46, 101.0), 16.0), (64, (200.0, 25.0, 270.5), 0.5)):
        times = [0.0, 1.3, 7.77, loop * 0.999]
        ref = ocean.packed_spectra_batch(grid, [(*state, t) for t in times] + [(*state, 0.1)], spectrum, 3, loop)[:4]
        one = np.concatenate([ocean.packed_spectra_batch(grid, [(*state, t)], spectrum, 3, loop) for t in times])
        table = ocean._STATIC.local.table
        assert table is not None and table[0][0] == grid and table[0][1:4] == state  # the tabulated path ran
        assert np.array_equal(ref.view(np.uint32), one.view(np.uint32)), (grid, state, loop)
    # another state is computed afresh (and tabulated on its second call), never from the stale table
    a = ocean.packed_spectra_batch(32, [(31.0, 4.0, 0.0, 0.5)], spectrum, 3, 8.0)
    b = ocean.packed_spectra_batch(32, [(31.0, 4.0, 0.0, 0.5), (31.0, 4.0, 0.0, 0.5)], spectrum, 3, 8.0)[:1]
    assert np.array_equal(a, b)
