/* The wave spectra and quantised dispersion of stillwave.render.spectrum, ported line by line
 * (paper §5; Tessendorf 2001; Elfouhaily et al. 1997 with the demo's constants). Double
 * precision, like the numba kernels, so the initial spectrum h0 equals the offline renderer's.
 * Like ocean._radial_tables, S is tabulated against |k|. The seeded standard normals (xi) come from Python (numpy's PCG64), inlined in the page. */
"use strict";
const SWSpectrum = (() => {
  const G = 9.81, KM = 370.0, CM = 0.23, OMEGA_C = 0.84, GAMMA = 1.7, PHILLIPS_ALPHA = 0.0081;
  const SPECTRA = { elfouhaily: 0, phillips: 1 };

  function dispersion(k, sid) {
    if (sid === 0) return Math.sqrt(G * k * (1.0 + (k / KM) * (k / KM)));
    return Math.sqrt(G * k);
  }

  function elfouhaily(k, cosPhi, wind) {
    if (k <= 0.0) return 0.0;
    const kp = G * (OMEGA_C / wind) ** 2;
    const c = dispersion(k, 0) / k;
    const cp = dispersion(kp, 0) / kp;
    const lpm = Math.exp(-1.25 * (kp / k) ** 2);
    const sigma = 0.08 * (1.0 + 4.0 * OMEGA_C ** -3.0);
    const bigGamma = Math.exp(-((Math.sqrt(k / kp) - 1.0) ** 2) / (2.0 * sigma * sigma));
    const jp = GAMMA ** bigGamma;
    const fp = lpm * jp * Math.exp(-OMEGA_C / Math.sqrt(10.0) * (Math.sqrt(k / kp) - 1.0));
    const alphap = 0.006 * Math.sqrt(OMEGA_C);
    const bl = 0.5 * alphap * cp / c * fp;
    const z0 = 3.7e-5 * wind * wind / G * (wind / cp) ** 0.9;
    const ustar = 0.41 * wind / Math.log(10.0 / z0);
    const alpham = ustar < CM ? 0.01 * (1.0 + Math.log(ustar / CM)) : 0.01 * (1.0 + 3.0 * Math.log(ustar / CM));
    const fm = Math.exp(-0.25 * (k / KM - 1.0) ** 2);
    const bh = 0.5 * alpham * CM / c * fm * lpm;
    const a0 = Math.log(2.0) / 4.0;
    const am = 0.13 * ustar / CM;
    const delta = Math.tanh(a0 + 4.0 * (c / cp) ** 2.5 + am * (CM / c) ** 2.5);
    const cos2phi = 2.0 * cosPhi * cosPhi - 1.0;
    const s = (1.0 / (2.0 * Math.PI)) * k ** -4.0 * (bl + bh) * (1.0 + delta * cos2phi);
    return Math.max(s, 0.0);
  }

  function phillips(k, cosPhi, wind) {
    if (k <= 0.0) return 0.0;
    const bigL = wind * wind / G;
    const smallL = bigL / 1000.0;
    return (PHILLIPS_ALPHA / Math.PI) * k ** -4.0 * Math.exp(-1.0 / (k * bigL) ** 2) * cosPhi * cosPhi
      * Math.exp(-k * k * smallL * smallL);
  }

  function spectrumValue(k, cosPhi, wind, sid) {
    return sid === 0 ? elfouhaily(k, cosPhi, wind) : phillips(k, cosPhi, wind);
  }

  function quantisedOmega(k, sid, omega0) {
    if (k <= 0.0) return 0.0;
    const w = dispersion(k, sid);
    let m = Math.floor(w / omega0 + 0.5);
    if (m < 1.0) m = 1.0;
    return m * omega0;
  }

  // the radial tables of ocean._radial_tables: S(k, phi) = A(k) (1 + Delta(k) cos 2phi)
  const TABLE_SIZE = 4096;
  function radialTables(grid, patch, wind, sid) {
    const amp = new Float64Array(TABLE_SIZE), spread = new Float64Array(TABLE_SIZE);
    const kmax = Math.sqrt(2.0) * Math.PI * grid / patch * 1.0001;
    for (let i = 0; i < TABLE_SIZE; i++) {
      const k = kmax * i / (TABLE_SIZE - 1);
      if (k <= 0.0) continue;
      const along = spectrumValue(k, 1.0, wind, sid), across = spectrumValue(k, 0.0, wind, sid);
      const a = 0.5 * (along + across);
      amp[i] = a;
      spread[i] = a > 0.0 ? (along - across) / (2.0 * a) : 0.0;
    }
    return { amp, spread, kmax };
  }

  /* The time-independent part of the packed spectra of stillwave.render.ocean._spectrum_row:
   * per texel [iz][ix], (am*xr, am*xi, am*yr, am*yi) with y the normals at -k, and
   * (kx, kz, omega / omega0, 1/k). Returns two Float32Arrays of grid*grid*4. */
  function initialSpectrum(xi, grid, patch, wind, windDirDeg, spectrum, loopSeconds) {
    const sid = SPECTRA[spectrum];
    const dk = 2.0 * Math.PI / patch;
    const th = windDirDeg * Math.PI / 180.0;
    const wx = Math.cos(th), wz = Math.sin(th);
    const omega0 = 2.0 * Math.PI / loopSeconds;
    const { amp, spread, kmax } = radialTables(grid, patch, wind, sid);
    const scale = (TABLE_SIZE - 1) / kmax;
    const h0 = new Float32Array(grid * grid * 4);
    const kw = new Float32Array(grid * grid * 4);
    for (let iz = 0; iz < grid; iz++) {
      const nz = iz < grid / 2 ? iz : iz - grid;
      const kz = nz * dk;
      const mz = (grid - iz) % grid;
      for (let ix = 0; ix < grid; ix++) {
        const nx = ix < grid / 2 ? ix : ix - grid;
        const kx = nx * dk;
        const k = Math.sqrt(kx * kx + kz * kz);
        const o = (iz * grid + ix) * 4;
        if (k === 0.0) continue;
        const mx = (grid - ix) % grid;
        const cosphi = (kx * wx + kz * wz) / k;
        const fi = k * scale;
        let i0 = Math.trunc(fi);
        if (i0 >= TABLE_SIZE - 1) i0 = TABLE_SIZE - 2;
        const tt = fi - i0;
        const a = amp[i0] * (1.0 - tt) + amp[i0 + 1] * tt;
        const d = spread[i0] * (1.0 - tt) + spread[i0 + 1] * tt;
        const s = Math.max(0.0, a * (1.0 + d * (2.0 * cosphi * cosphi - 1.0)));
        const am = Math.sqrt(s * 0.5) * dk * 0.7071067811865476;
        const ia = (iz * grid + ix) * 2, ib = (mz * grid + mx) * 2;
        h0[o] = am * xi[ia]; h0[o + 1] = am * xi[ia + 1];
        h0[o + 2] = am * xi[ib]; h0[o + 3] = am * xi[ib + 1];
        kw[o] = kx; kw[o + 1] = kz;
        // omega * t is reduced mod 2 pi in the phase shader: store omega / omega0 (an integer)
        kw[o + 2] = quantisedOmega(k, sid, omega0) / omega0; kw[o + 3] = 1.0 / k;
      }
    }
    return { h0, kw };
  }

  return { dispersion, elfouhaily, phillips, spectrumValue, quantisedOmega, radialTables, initialSpectrum, SPECTRA };
})();
