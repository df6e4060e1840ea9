"""The Elfouhaily spectrum against values computed here, independently of stillwave's code, from the
published equations of Elfouhaily, Chapron, Katsaros & Vandemark 1997, "A unified directional
spectrum for long and short wind-driven waves", J. Geophys. Res. 102(C7), 15781-15796.

Nothing below imports a constant or a helper from stillwave.render.spectrum: the constants are the
paper's literals (km = 370 rad/m, cm = 0.23 m/s, Omega_c = 0.84 for a fully developed sea,
gamma = 1.7, kappa = 0.41, ...), so a wrong constant in the code (KM, CM, ...) fails here, where the
self-consistency tests (radial_factors vs spectrum_value) cannot see it.

The paper's equations used (its numbering):
- dispersion with capillarity, c(k) = sqrt(g/k (1 + (k/km)^2)), km = 370 rad/m;
- k0 = g / U10^2, kp = k0 Omega_c^2 (3);  cp = c(kp);  Omega = U10 / cp;
- Lpm = exp(-5/4 (kp/k)^2);  Jp = gamma^Gamma, Gamma = exp(-(sqrt(k/kp) - 1)^2 / (2 sigma^2)),
  sigma = 0.08 (1 + 4 Omega_c^-3), gamma = 1.7 for 0.84 <= Omega_c < 1;
- long waves: Bl = 1/2 alpha_p (cp/c) Fp, alpha_p = 6e-3 sqrt(Omega),
  Fp = Lpm Jp exp(-Omega/sqrt(10) (sqrt(k/kp) - 1)) (31)-(34);
- short waves: Bh = 1/2 alpha_m (cm/c) Fm, Fm = Lpm Jp exp(-1/4 (k/km - 1)^2) (40)-(41),
  alpha_m = 0.01 (1 + ln(u*/cm)) for u* <= cm, 0.01 (1 + 3 ln(u*/cm)) otherwise (44);
- u* = kappa U10 / ln(10 / z0), z0 = 3.7e-5 (U10^2 / g) (U10 / cp)^0.9 (66), kappa = 0.41;
- spreading: Delta(k) = tanh(a0 + ap (c/cp)^2.5 + am (cm/c)^2.5), a0 = ln 2 / 4, ap = 4,
  am = 0.13 u*/cm (57);
- S(k) = k^-3 (Bl + Bh); Psi(k, phi) = S(k) / (2 pi) (1 + Delta cos 2 phi) per dk dphi, so the value
  per dkx dkz that the renderer samples is Psi / k.

Where the code and the paper part: the code's Fm (the authors' demo, after David Li's "waves") has
no Jp. Jp differs from 1 only near the spectral peak; the points of the exact comparison are chosen
where Gamma < 1e-9 (k >= 30 kp), and ``test_near_the_peak_only_the_documented_jp_differs`` bounds
the difference at the peak.
"""

from __future__ import annotations

import math

import pytest

from stillwave.render.spectrum import SPECTRA, dispersion, spectrum_value

G = 9.81  # the code's g; the paper's formulas take g as given


def _paper(k: float, u10: float, cos_phi: float, jp_in_fm: bool = True, km: float = 370.0, cm: float = 0.23) -> float:
    omega_c, gamma, kappa = 0.84, 1.7, 0.41

    def c_of(kk):
        return math.sqrt(G / kk * (1.0 + (kk / km) ** 2))

    kp = G / u10**2 * omega_c**2
    cp = c_of(kp)
    omega = u10 / cp
    c = c_of(k)
    lpm = math.exp(-1.25 * (kp / k) ** 2)
    sigma = 0.08 * (1.0 + 4.0 / omega_c**3)
    big_gamma = math.exp(-((math.sqrt(k / kp) - 1.0) ** 2) / (2.0 * sigma**2))
    jp = gamma**big_gamma
    fp = lpm * jp * math.exp(-omega / math.sqrt(10.0) * (math.sqrt(k / kp) - 1.0))
    bl = 0.5 * 6e-3 * math.sqrt(omega) * (cp / c) * fp
    z0 = 3.7e-5 * u10**2 / G * (u10 / cp) ** 0.9
    ustar = kappa * u10 / math.log(10.0 / z0)
    alpha_m = 0.01 * (1.0 + (math.log(ustar / cm) if ustar <= cm else 3.0 * math.log(ustar / cm)))
    fm = lpm * (jp if jp_in_fm else 1.0) * math.exp(-0.25 * (k / km - 1.0) ** 2)
    bh = 0.5 * alpha_m * (cm / c) * fm
    delta = math.tanh(math.log(2.0) / 4.0 + 4.0 * (c / cp) ** 2.5 + 0.13 * ustar / cm * (cm / c) ** 2.5)
    s = k**-3 * (bl + bh)
    cos2 = 2.0 * cos_phi * cos_phi - 1.0
    return s / (2.0 * math.pi) * (1.0 + delta * cos2) / k


def _gamma_exponent(k, u10):
    kp = G / u10**2 * 0.84**2
    sigma = 0.08 * (1.0 + 4.0 / 0.84**3)
    return math.exp(-((math.sqrt(k / kp) - 1.0) ** 2) / (2.0 * sigma**2))


# (k rad/m, U10 m/s): gentle breeze to gale, short gravity waves to capillaries (u* below and
# above cm: U10 = 3 gives u* ~ 0.1 m/s < 0.23, U10 = 10 and 20 give u* > 0.23)
POINTS = [(25.0, 3.0), (370.0, 3.0), (2000.0, 3.0), (3.0, 10.0), (40.0, 10.0), (370.0, 10.0), (1500.0, 10.0),
          (0.6, 20.0), (8.0, 20.0), (200.0, 20.0), (900.0, 20.0)]


@pytest.mark.parametrize("k,u10", POINTS)
def test_elfouhaily_matches_the_published_formulas(k, u10):
    assert _gamma_exponent(k, u10) < 1e-9  # Jp = 1 here to 1e-9: the paper's Fm and the demo's agree
    for cos_phi in (1.0, 0.6, 0.0, -0.8):
        want = _paper(k, u10, cos_phi)
        got = spectrum_value(k, cos_phi, u10, SPECTRA["elfouhaily"])
        assert got == pytest.approx(want, rel=1e-7), (k, u10, cos_phi)


@pytest.mark.parametrize("name", ["km", "cm"])
def test_the_comparison_sees_a_5_percent_error_in_km_or_cm(name):
    # the tolerance above (1e-7) is far below what a wrong constant moves: 5% in km or cm moves the
    # spectrum by more than 0.5% at some of the points
    moved = max(abs(_paper(k, u, 1.0, **{name: (370.0 if name == "km" else 0.23) * 1.05}) / _paper(k, u, 1.0) - 1.0)
                for k, u in POINTS)
    assert moved > 5e-3


@pytest.mark.parametrize("k,u10", [(0.02, 10.0), (0.069, 10.0), (0.12, 10.0), (0.0173, 20.0), (0.8, 3.0)])
def test_near_the_peak_only_the_documented_jp_differs(k, u10):
    # near the peak the code follows the demo (no Jp in Fm); everything else is the paper's, but for
    # Omega: the code takes Omega = Omega_c where the paper's U10 / cp differs by the capillary term
    # of cp, (kp / km)^2 / 2 (5e-6 at U10 = 3 m/s)
    for cos_phi in (1.0, 0.0):
        got = spectrum_value(k, cos_phi, u10, SPECTRA["elfouhaily"])
        assert got == pytest.approx(_paper(k, u10, cos_phi, jp_in_fm=False), rel=2e-5)
        assert got == pytest.approx(_paper(k, u10, cos_phi), rel=0.05)


@pytest.mark.parametrize("k", [0.05, 1.0, 100.0, 370.0, 3000.0])
def test_capillary_dispersion_published(k):
    # omega^2 = g k (1 + (k / km)^2), km = 370 rad/m (the paper's c(k) times k)
    assert dispersion(k, SPECTRA["elfouhaily"]) == pytest.approx(math.sqrt(G * k * (1.0 + (k / 370.0) ** 2)), rel=1e-12)
