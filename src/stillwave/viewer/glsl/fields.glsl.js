/* Tessendorf's FFT ocean (paper §5), step 3: the pyramid's level 0, (Dx, eta, Dz, sx, sz) with
 * the exact normal of the displaced surface (stillwave.render.ocean._fields_row). */
"use strict";
SW_GLSL.fields = /* glsl */ `
#include <constants>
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
