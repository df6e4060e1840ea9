/* Tessendorf's FFT ocean on the GPU (paper §5; Tessendorf 2001), mirroring
 * stillwave.render.ocean: the packed spectra of eight real fields at time t, a Stockham radix-2
 * inverse FFT (e^{+i}, unnormalised, like scipy's ifft2(norm="forward")), the exact normal of
 * the displaced surface as effective slopes, and a 2x2 box-filtered mip pyramid. */
"use strict";
SW_GLSL.phase = /* glsl */ `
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
SW_GLSL.fft = /* glsl */ `
// one Stockham radix-2 pass of the inverse DFT along x (uHorizontal) or y, on 4 complex numbers
uniform sampler2D uIn0;
uniform sampler2D uIn1;
uniform int uN;
uniform int uSub;        // subtransform size of this pass: 2, 4, ..., N
uniform int uHorizontal;
layout(location = 0) out vec4 out0;
layout(location = 1) out vec4 out1;
vec2 cmul(vec2 a, vec2 b) { return vec2(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }
void main() {
  ivec2 c = ivec2(gl_FragCoord.xy);
  int idx = uHorizontal == 1 ? c.x : c.y;
  int halfSub = uSub / 2;
  int ev = (idx / uSub) * halfSub + (idx % halfSub);
  int od = ev + uN / 2;
  ivec2 ce = uHorizontal == 1 ? ivec2(ev, c.y) : ivec2(c.x, ev);
  ivec2 co_ = uHorizontal == 1 ? ivec2(od, c.y) : ivec2(c.x, od);
  float ang = 2.0 * PI * float(idx % uSub) / float(uSub);
  vec2 w = vec2(cos(ang), sin(ang));
  vec4 e0 = texelFetch(uIn0, ce, 0), o0 = texelFetch(uIn0, co_, 0);
  vec4 e1 = texelFetch(uIn1, ce, 0), o1 = texelFetch(uIn1, co_, 0);
  out0 = vec4(e0.xy + cmul(w, o0.xy), e0.zw + cmul(w, o0.zw));
  out1 = vec4(e1.xy + cmul(w, o1.xy), e1.zw + cmul(w, o1.zw));
}
`;
SW_GLSL.fields = /* glsl */ `
// level 0 of the pyramid: (Dx, eta, Dz, sx) and (sz); n = dP/dz x dP/dx of the displaced
// surface P = (x + lam Dx, eta, z + lam Dz), n ~ (-sx, 1, -sz) (ocean._fields_and_mips)
uniform sampler2D uAB;
uniform sampler2D uCD;
uniform float uLambda;
layout(location = 0) out vec4 outA;
layout(location = 1) out vec4 outB;
void main() {
  ivec2 c = ivec2(gl_FragCoord.xy);
  vec4 ab = texelFetch(uAB, c, 0), cd = texelFetch(uCD, c, 0);
  float eta = ab.x, dx = ab.y, dz = ab.z, ex = ab.w, ez = cd.x, dxx = cd.y, dzz = cd.z, dxz = cd.w;
  float txx = 1.0 + uLambda * dxx, txy = ex, txz = uLambda * dxz;
  float tzx = uLambda * dxz, tzy = ez, tzz = 1.0 + uLambda * dzz;
  float nx = tzy * txz - tzz * txy;
  float ny = tzz * txx - tzx * txz;
  float nz = tzx * txy - tzy * txx;
  ny = max(ny, MIN_NORMAL_Y);  // folded or nearly vertical facet
  float sx = clamp(-nx / ny, -MAX_SLOPE, MAX_SLOPE);
  float sz = clamp(-nz / ny, -MAX_SLOPE, MAX_SLOPE);
  outA = vec4(dx, eta, dz, sx);
  outB = vec4(sz, 0.0, 0.0, 0.0);
}
`;
SW_GLSL.downsample = /* glsl */ `
// next mip level: the mean of 2x2 texels (the base level is bound as level 0)
uniform sampler2D uSrcA;
uniform sampler2D uSrcB;
layout(location = 0) out vec4 outA;
layout(location = 1) out vec4 outB;
void main() {
  ivec2 c = 2 * ivec2(gl_FragCoord.xy);
  outA = 0.25 * (texelFetch(uSrcA, c, 0) + texelFetch(uSrcA, c + ivec2(1, 0), 0)
               + texelFetch(uSrcA, c + ivec2(0, 1), 0) + texelFetch(uSrcA, c + ivec2(1, 1), 0));
  outB = 0.25 * (texelFetch(uSrcB, c, 0) + texelFetch(uSrcB, c + ivec2(1, 0), 0)
               + texelFetch(uSrcB, c + ivec2(0, 1), 0) + texelFetch(uSrcB, c + ivec2(1, 1), 0));
}
`;
