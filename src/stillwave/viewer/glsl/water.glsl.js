/* The frame: water over the photo (paper §5; stillwave.render.kernel.shade_frames), with the
 * reflection from the full march (reference) or the precomputed collisions (supplemental
 * "Rendering optimizations"), beach balls (paper §6, Fig. 9a), the time-lapse blend of textures
 * (paper §6, Fig. 9b) and either surface geometry. */
"use strict";
SW_GLSL.water = /* glsl */ `
#include <constants>
#include <camera>
#include <surface>
#include <walls>
#include <precomputeCommon>
#include <reflectPrecomputed>
#include <shading>
#include <balls>
uniform sampler2D uPhoto0;
uniform sampler2D uPhoto1;
uniform sampler2D uRefl0;
uniform sampler2D uRefl1;
uniform float uBlend;      // time-lapse: weight of set 1's textures
out vec4 outColor;

#ifndef TIMELAPSE
#define TIMELAPSE 0
#endif
#if TIMELAPSE
vec3 photoAt(vec2 uv) { return mix(texture(uPhoto0, uv).rgb, texture(uPhoto1, uv).rgb, uBlend); }
vec3 reflAt(vec2 uv) { return mix(texture(uRefl0, uv).rgb, texture(uRefl1, uv).rgb, uBlend); }
#else
vec3 photoAt(vec2 uv) { return texture(uPhoto0, uv).rgb; }
vec3 reflAt(vec2 uv) { return texture(uRefl0, uv).rgb; }
#endif

// compile-time variants (a uniform branch still costs its dead side on some GPUs and on
// SwiftShader): MODE 0 full march, 1 precomputed collisions, 2 no walls (benchmark floor);
// BALLS 0/1; TIMELAPSE 0/1 (blend two sets' textures); GEOMETRY 0 per-pixel intersection, 1 projected grid; DEBUG 0 the frame, 1 T, 2 F, 3/4 texture u/v, 5/6/7 r (16-bit encodings, tests)
#ifndef MODE
#define MODE 1
#endif
#ifndef BALLS
#define BALLS 0
#endif
#ifndef DEBUG
#define DEBUG 0
#endif
#ifndef GEOMETRY
#define GEOMETRY 0
#endif
#if GEOMETRY == 1
#include <gridVaryings>
#endif
void main() {
  ivec2 pix = ivec2(int(gl_FragCoord.x), int(uOutSize.y) - 1 - int(gl_FragCoord.y));
  vec2 uv = pixelUV(vec2(pix) + 0.5);
  vec3 ph = photoAt(uv);
  float alpha = texture(uMask, uv).x;
  vec3 d = camRay(uv);
  float t0 = d.y < -1e-4 ? uCamH / -d.y : 1e30;
#if BALLS
  // a ball seen directly, above the water line
  vec3 eye = vec3(0.0, uCamH, 0.0);
  int bi = -1; vec3 bc;
  float tb = hitBalls(eye, d, 0.0, bi, bc);
  if (tb > 0.0 && eye.y + tb * d.y < bc.y - BALL_FLOAT * uBalls[bi].z) tb = -1.0;
  if (alpha <= 0.0 || t0 > MAX_DISTANCE) {
    outColor = vec4(tb > 0.0 ? ballShade(bi, bc, eye + tb * d) : ph, 1.0);
    return;
  }
#else
  if (alpha <= 0.0 || t0 > MAX_DISTANCE) { outColor = vec4(ph, 1.0); return; }
#endif
  float fade = (-d.y - 1e-4) / HORIZON_FADE;
  if (fade < 1.0) alpha *= fade;
  vec3 p; vec2 slope;
#if GEOMETRY == 1
  // the projected grid: the rasterised displaced surface point, slopes at its plane point
  p = vWorld;
  vec4 sa; float sb;
  sampleSurface(vPlane, vLod, sa, sb);
  slope = vec2(sa.w, sb);
  d = normalize(p - vec3(0.0, uCamH, 0.0));
#else
  float lod = footprintLod(t0, uPix, d.y);
  intersectSurface(d, t0, lod, p, slope);
#endif
#if BALLS
  if (tb > 0.0 && tb < length(p - eye)) {
    outColor = vec4(ballShade(bi, bc, eye + tb * d), 1.0);
    return;
  }
#endif
  vec3 n = vec3(-slope.x, 1.0, -slope.y) / sqrt(slope.x * slope.x + 1.0 + slope.y * slope.y);
  float cosi = -dot(d, n);
  if (cosi < 0.0) cosi = -cosi;  // a facet facing away: use its mirror
  vec3 r = d + 2.0 * cosi * n;
  // a steep facet can send the reflection into the water: keep it above the plane, at a
  // fraction of the view ray's own elevation (a flat mirror is never altered)
  r.y = max(r.y, MIN_REFLECT_FRACTION * -d.y);
  r = normalize(r);
  float fr = fresnelTerm(cosi);
#if DEBUG >= 3
  vec2 tuv = reflectFullMarch(p, r);
  float val = DEBUG == 3 ? tuv.x : DEBUG == 4 ? tuv.y : 0.5 * (1.0 + (DEBUG == 5 ? r.x : DEBUG == 6 ? r.y : r.z));
  float x = floor(clamp(val, 0.0, 1.0) * 65535.0 + 0.5);
  outColor = vec4(floor(x / 256.0) / 255.0, mod(x, 256.0) / 255.0, 0.0, 1.0);
  return;
#endif
#if MODE == 1
  vec3 tcol = reflAt(reflectPrecomputed(pix, p, r));
#elif MODE == 2
  vec3 tcol = reflAt(missUV(p, r));
#else
  vec3 tcol = reflAt(reflectFullMarch(p, r));
#endif
  vec3 refl = REFLECT_TEXTURE_WEIGHT * tcol + (1.0 - REFLECT_TEXTURE_WEIGHT) * shRadiance(r);
  vec3 oc = uOC;
#if BALLS
  if (uBallReflection == 1) {
    int ri; vec3 rc;
    float tr = hitBalls(p, r, 1e-3, ri, rc);
    if (tr > 0.0) refl = ballShade(ri, rc, p + tr * r);  // the ball in the reflection
  }
  if (uBallRefraction == 1) {
    vec3 rt = refract(d, n, 1.0 / WATER_IOR);
    int ui; vec3 uc;
    float tu = hitBalls(p, rt, 1e-3, ui, uc);          // and seen through the water
    if (tu > 0.0) oc = mix(oc, ballShade(ui, uc, p + tu * rt), exp(-tu / UNDERWATER_LENGTH));
  }
#endif
#if DEBUG == 1
  outColor = vec4(tcol, 1.0); return;
#elif DEBUG == 2
  outColor = vec4(vec3(fr), 1.0); return;
#endif
  vec3 col = clamp(refl * (fr + (1.0 - fr) * oc), 0.0, 1.0);
  outColor = vec4(alpha * col + (1.0 - alpha) * ph, 1.0);
}
`;
