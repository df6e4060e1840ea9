/* Tessendorf's FFT ocean (paper §5; Tessendorf 2001), step 1: the packed spectra of eight real
 * fields at time t, mirroring stillwave.render.ocean._spectrum_row. */
"use strict";
SW_GLSL.phase = /* glsl */ `
#include <constants>
// h(k, t) = h0(k) e^{i w t} + conj(h0(-k)) e^{-i w t}; A = eta + i Dx, B = Dz + i eta_x,
// C = eta_z + i Dxx, D = Dzz + i Dxz (ocean._packed_spectra)
uniform sampler2D uH0;    // (amp xr, amp xi, amp yr, amp yi)
uniform sampler2D uKW;    // (kx, kz, omega / omega0, 1 / k)
uniform float uTimeFrac;  // t / T
layout(location = 0) out vec4 outAB;
layout(location = 1) out vec4 outCD;
vec2 mulI(vec2 z) { return vec2(-z.y, z.x); }
void main() {
  ivec2 c = ivec2(gl_FragCoord.xy);
  vec4 h0 = texelFetch(uH0, c, 0);
  vec4 kw = texelFetch(uKW, c, 0);
  if (kw.w == 0.0) { outAB = vec4(0.0); outCD = vec4(0.0); return; }
  float ph = 2.0 * PI * fract(kw.z * uTimeFrac);
  float co = cos(ph), sn = sin(ph);
  vec2 h = vec2(h0.x * co - h0.y * sn + h0.z * co - h0.w * sn,
                h0.x * sn + h0.y * co - h0.z * sn - h0.w * co);
  float kx = kw.x, kz = kw.y, ik = kw.w;
  vec2 dx = -kx * ik * mulI(h);
  vec2 dz = -kz * ik * mulI(h);
  vec2 ex = kx * mulI(h);
  vec2 ez = kz * mulI(h);
  vec2 dxx = (kx * kx * ik) * h;
  vec2 dzz = (kz * kz * ik) * h;
  vec2 dxz = (kx * kz * ik) * h;
  outAB = vec4(h + mulI(dx), dz + mulI(ex));
  outCD = vec4(ez + mulI(dxx), dzz + mulI(dxz));
}
`;
