/* Tessendorf's FFT ocean (paper §5), step 2: one Stockham radix-2 pass of the inverse DFT
 * (e^{+i}, unnormalised, like scipy's ifft2(norm="forward")) on four complex numbers. */
"use strict";
SW_GLSL.fft = /* glsl */ `
#include <constants>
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
