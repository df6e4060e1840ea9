/* The displaced ocean surface seen through a pixel (paper §5; docs/RENDERER.md "Intersection"),
 * mirroring stillwave.render.kernel: trilinear pyramid sample at the pixel's footprint, and the
 * fixed-point steps that invert the choppy horizontal displacement. */
"use strict";
SW_GLSL.surface = /* glsl */ `
#include <constants>
uniform sampler2D uSurfA;  // (Dx, eta, Dz, sx), mip pyramid, REPEAT
uniform sampler2D uSurfB;  // (sz)
uniform float uPatch;      // patch side (m)
uniform float uGrid;       // texels per side at level 0
uniform float uTopLevel;   // levels - 1
uniform float uLambda;     // choppiness
uniform float uLodBias;
uniform float uPix;        // angular size of one output pixel (tangent units)

// (Dx, eta, Dz, sx, sz) at plane point xz
void sampleSurface(vec2 xz, float lod, out vec4 a, out float b) {
  float l = clamp(lod, 0.0, uTopLevel);
  vec2 uv = xz / uPatch;
  a = textureLod(uSurfA, uv, l);
  b = textureLod(uSurfB, uv, l).x;
}

// level of detail of a pixel's footprint: t0 = distance to the plane, pix = angular pixel size
float footprintLod(float t0, float pix, float dy) {
  float cell0 = uPatch / uGrid;
  float foot = t0 * pix / sqrt(-dy);
  return foot > cell0 ? log2(foot / cell0) + uLodBias : uLodBias;
}

// the surface point p seen along d (d.y < 0) and its slopes (sx, sz): INTERSECT_STEPS
// fixed-point steps on the nearest mip level invert the displacement, then one trilinear sample
bool intersectSurface(vec3 d, float t0, float lod, out vec3 p, out vec2 slope) {
  vec2 q = t0 * d.xz;
  vec4 a; float b;
  float lev = min(floor(lod + 0.5), uTopLevel);
  for (int it = 0; it < INTERSECT_STEPS; it++) {
    a = textureLod(uSurfA, q / uPatch, lev);  // (Dx, eta, Dz) only: the slopes are not needed yet
    float t = (uCamH - a.y) / -d.y;
    q = t * d.xz - uLambda * a.xz;
  }
  sampleSurface(q, lod, a, b);
  float t = (uCamH - a.y) / -d.y;
  if (t <= 0.0) t = t0;
  p = vec3(t * d.x, uCamH + t * d.y, t * d.z);
  slope = vec2(a.w, b);
  return true;
}
`;
