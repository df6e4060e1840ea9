/* Image-based reflection (paper §5, "Image-based reflection", steps 1-4) and the supplemental's
 * "Rendering optimizations": the first and last wall collisions of 16 reflection directions per
 * 4x4 pixel block, precomputed once per view and reused every frame.
 * Mirrors stillwave.render.kernel.reflect_lookup (the full march is the reference mode). */
"use strict";
SW_GLSL.walls = /* glsl */ `
uniform sampler2D uMask;      // R8, the water mask (255 = water)
uniform sampler2D uBoundary;  // R32F, NDC y of the water boundary below each pixel (9 = none)
uniform int uSteps;           // march steps

// nearest texel of the mask/boundary map (kernel._mask_at)
ivec2 maskTexel(vec2 uv) {
  ivec2 sz = textureSize(uMask, 0);
  return clamp(ivec2(floor(uv * vec2(sz))), ivec2(0), sz - 1);
}
float maskAt(vec2 uv) { return texelFetch(uMask, maskTexel(uv), 0).x; }

// steps 2-4 for one candidate wall pixel q: the wall proxy stands on the water plane under the
// boundary below q; the ray's point C at that wall must lie above the water and not project
// onto water (is the wall tall enough?); texUV = the mirrored collision's image position.
bool wallHit(vec3 p, vec3 r, vec2 q, out vec2 texUV) {
  texUV = vec2(0.0);
  ivec2 tq = maskTexel(q);
  if (texelFetch(uMask, tq, 0).x >= MASK_WATER) return false;
  float yb = texelFetch(uBoundary, tq, 0).x;
  float rh2 = r.x * r.x + r.z * r.z;
  if (yb > NO_BOUNDARY_LIMIT || rh2 < 1e-12) return false;
  float a = (2.0 * q.x - 1.0) * uTanHalf * uAspect;
  float b = yb * uTanHalf;
  vec3 w = uCamF + a * uCamR + b * uCamU;
  vec2 f;
  if (w.y < -1e-9) {
    f = (uCamH / -w.y) * w.xz;
    float fl = length(f);
    if (fl > FAR_WALL) f *= FAR_WALL / fl;
  } else {
    float hn = length(w.xz);
    if (hn < 1e-12) return false;
    f = w.xz / hn * FAR_WALL;
  }
  float tc = dot(f - p.xz, r.xz) / rh2;
  if (tc <= 0.0) return false;
  vec3 c = p + tc * r;
  if (c.y <= 0.0) return false;
  vec2 cuv;
  if (!projectPoint(c, cuv)) return false;
  if (cuv.y > 1.0) return false;
  if (cuv.y >= 0.0 && cuv.x >= 0.0 && cuv.x <= 1.0 && maskAt(cuv) >= MASK_WATER) return false;
  vec2 muv;
  if (!projectPoint(vec3(c.x, -c.y, c.z), muv)) return false;
  texUV = clamp(muv, 0.0, 1.0);
  return true;
}

// no wall: the closest texel to where the mirrored ray goes
vec2 missUV(vec3 p, vec3 r) {
  vec2 m;
  if (dot(vec3(r.x, -r.y, r.z), uCamF) > 1e-6 && projectDir(vec3(r.x, -r.y, r.z), m)) return clamp(m, 0.0, 1.0);
  vec2 u0;
  projectPoint(p, u0);
  return clamp(u0, 0.0, 1.0);
}

// the screen segment of the ray p + t r: start u0, direction du, length smax (false: none)
bool marchSegment(vec3 p, vec3 r, out vec2 u0, out vec2 du, out float smax) {
  du = vec2(0.0); smax = 0.0;
  if (!projectPoint(p, u0)) return false;
  float lim = 1e30;
  if (dot(r, uCamF) > 1e-6) {
    vec2 vp;
    projectDir(r, vp);
    du = vp - u0;
    lim = 1.0;
  } else {
    float eps = 1e-3 * length(vec3(p.x, p.y - uCamH, p.z)) + 1e-3;
    vec2 u2;
    if (!projectPoint(p + eps * r, u2)) return false;
    du = u2 - u0;
    float n = length(du);
    if (n < 1e-12) return false;
    du /= n;
  }
  smax = lim;
  if (du.x > 1e-12) smax = min(smax, (1.0 - u0.x) / du.x);
  else if (du.x < -1e-12) smax = min(smax, -u0.x / du.x);
  if (du.y > 1e-12) smax = min(smax, (1.0 - u0.y) / du.y);
  else if (du.y < -1e-12) smax = min(smax, -u0.y / du.y);
  return smax > 0.0 && smax < 1e29;
}

// the reference: march the whole segment per pixel (kernel.reflect_lookup)
vec2 reflectFullMarch(vec3 p, vec3 r) {
  vec2 u0, du; float smax;
  if (marchSegment(p, r, u0, du, smax)) {
    for (int k = 1; k <= 512; k++) {
      if (k > uSteps) break;
      vec2 q = u0 + (smax * float(k) / float(uSteps)) * du;
      vec2 tuv;
      if (wallHit(p, r, q, tuv)) return tuv;
    }
  }
  return missUV(p, r);
}
`;
SW_GLSL.precomputeCommon = /* glsl */ `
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
SW_GLSL.precompute = /* glsl */ `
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
SW_GLSL.reflectPrecomputed = /* glsl */ `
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
