/* Image-based reflection (paper §5, "Image-based reflection", steps 1-4): the wall proxies on the
 * water boundary, the collision check and the full per-pixel march (the reference mode), mirroring
 * stillwave.render.kernel.reflect_lookup. */
"use strict";
SW_GLSL.walls = /* glsl */ `
#include <constants>
#include <camera>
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
