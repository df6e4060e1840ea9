/* The supplemental's "Rendering optimizations": 4x4 pixel blocks, each with 16 reflection
 * directions over the hemisphere; shared by the precompute pass and the frame. */
"use strict";
SW_GLSL.precomputeCommon = /* glsl */ `
#include <constants>
#include <camera>
const int BLOCK = 4;          // pixels per block side (supplemental: 4x4 groups)
const int N_DIRS = 16;        // reflection directions per block
const float NO_HIT = -10.0;   // marks "no collision" in the precomputed texture
uniform vec4 uWindow;         // x0, y0, x1, y1 of the output in the full frame
uniform vec2 uOutSize;        // output pixels (w, h)

vec2 pixelUV(vec2 pix) {      // output pixel centre (x right, y down, continuous) -> full-frame uv
  return uWindow.xy + pix / uOutSize * (uWindow.zw - uWindow.xy);
}
// the block's representative ray: the flat-water mirror direction r0 at the centre of the
// block's bottom row (its nearest water: a wall in front of any of the block's pixels is in front
// of this point too), and the hemisphere's 16 directions: r0 turned about the vertical by
// 2 pi j / 16 (uniform in azimuth)
bool blockRay(ivec2 blk, out vec3 p0, out vec3 r0) {
  vec2 uv = pixelUV(vec2(blk * BLOCK) + vec2(0.5 * float(BLOCK), float(BLOCK) - 0.5));
  vec3 d = camRay(uv);
  p0 = vec3(0.0); r0 = vec3(0.0, 1.0, 0.0);
  if (d.y >= -1e-4) return false;
  float t0 = uCamH / -d.y;
  p0 = vec3(t0 * d.x, 0.0, t0 * d.z);
  r0 = normalize(vec3(d.x, -d.y, d.z));
  return true;
}
vec3 turnedDir(vec3 r0, float phi) {
  float c = cos(phi), s = sin(phi);
  return vec3(c * r0.x - s * r0.z, r0.y, s * r0.x + c * r0.z);
}
`;
