/* The supplemental's "Rendering optimizations": the precompute pass, one texel per (block,
 * direction) holding the screen positions of its first and last valid wall collisions; run only
 * when the view changes. */
"use strict";
SW_GLSL.precompute = /* glsl */ `
#include <constants>
#include <walls>
#include <precomputeCommon>
// one texel per (block, direction): (first.uv, last.uv) of the valid wall collisions' screen
// positions along the direction's march; NO_HIT where there is none
out vec4 outHits;
void main() {
  ivec2 c = ivec2(gl_FragCoord.xy);
  ivec2 blk = c / BLOCK;
  ivec2 sub = c - blk * BLOCK;
  int j = sub.x + BLOCK * sub.y;
  vec3 p0, r0;
  outHits = vec4(NO_HIT);
  if (!blockRay(blk, p0, r0)) return;
  vec3 r = turnedDir(r0, 2.0 * PI * float(j) / float(N_DIRS));
  vec2 u0, du; float smax;
  if (!marchSegment(p0, r, u0, du, smax)) return;
  bool found = false;
  for (int k = 1; k <= 512; k++) {
    if (k > uSteps) break;
    vec2 q = u0 + (smax * float(k) / float(uSteps)) * du;
    vec2 tuv;
    if (wallHit(p0, r, q, tuv)) {
      if (!found) outHits.xy = q;
      outHits.zw = q;
      found = true;
    }
  }
}
`;
