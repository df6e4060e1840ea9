/* The supplemental's "Rendering optimizations": the frame's reflection lookup from the
 * precomputed collisions, interpolated in screen space between the two directions around the
 * pixel's own reflected ray; no march. */
"use strict";
SW_GLSL.reflectPrecomputed = /* glsl */ `
#include <walls>
#include <precomputeCommon>
uniform sampler2D uHits;   // the precompute pass's output (texel per block and direction)
vec4 blockHits(ivec2 blk, int j) { return texelFetch(uHits, blk * BLOCK + ivec2(j % BLOCK, j / BLOCK), 0); }
// the reflection's texture coordinates from the collisions precomputed for the pixel's block:
// the two directions around r, their first collisions interpolated in screen space; when that
// point is no valid wall for this pixel's own ray, the nearer direction's first, then last
// collision; no valid one: the miss lookup. At most three wall checks, no march.
vec2 reflectPrecomputed(ivec2 pix, vec3 p, vec3 r) {
  ivec2 blk = pix / BLOCK;
  vec3 p0, r0;
  blockRay(blk, p0, r0);
  float phi = atan(r.z, r.x) - atan(r0.z, r0.x);
  float x = fract(phi / (2.0 * PI)) * float(N_DIRS);
  int j0 = int(floor(x)) % N_DIRS;
  int j1 = (j0 + 1) % N_DIRS;
  float w = x - floor(x);
  vec4 h0 = blockHits(blk, j0), h1 = blockHits(blk, j1);
  vec4 hn = w < 0.5 ? h0 : h1;
  vec2 tuv;
  bool ok0 = h0.x > NO_HIT + 1.0, ok1 = h1.x > NO_HIT + 1.0;
  if (ok0 && ok1 && wallHit(p, r, mix(h0.xy, h1.xy, w), tuv)) return tuv;
  if (hn.x > NO_HIT + 1.0) {
    if (wallHit(p, r, hn.xy, tuv)) return tuv;
    if (wallHit(p, r, hn.zw, tuv)) return tuv;
  }
  return missUV(p, r);
}
`;
