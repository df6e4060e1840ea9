/* The projected grid (paper §5; Johanson 2004): a screen-space mesh whose vertices are projected
 * onto the water plane, displaced by the ocean surface at the vertex's footprint and projected
 * back; the rasteriser interpolates the displaced surface point per pixel. The alternative to
 * the per-pixel intersection (the offline renderer's), which it approximates. */
"use strict";
SW_GLSL.gridVS = /* glsl */ `
#include <constants>
#include <camera>
#include <surface>
#include <precomputeCommon>
uniform vec2 uGridCells;   // grid cells (x, y) over the output
uniform float uGridSpacing;
uniform vec2 uGridMargin;  // pixels
out vec2 vPlane;           // the undisplaced plane point (m): where slopes are sampled
out vec3 vWorld;           // the displaced surface point
out float vLod;
const float FAR_DEPTH = 30000.0;  // m, beyond MAX_DISTANCE: the depth range of the grid
void main() {
  int cols = int(uGridCells.x) + 1;
  vec2 cell = vec2(float(gl_VertexID % cols), float(gl_VertexID / cols));
  // output pixels, y down; the grid overhangs the frame by uGridMargin so that the choppy
  // displacement never pulls its border into view
  vec2 pix = cell * uGridSpacing - uGridMargin;
  vec2 uv = pixelUV(pix);
  vec3 d = camRay(uv);
  d.y = min(d.y, -2e-4);                                  // vertices above the horizon: at the horizon
  d = normalize(d);
  float t0 = min(uCamH / -d.y, MAX_DISTANCE);
  vec2 q = t0 * d.xz;
  float lod = footprintLod(t0, uPix, d.y);
  vec4 a; float b;
  sampleSurface(q, lod, a, b);
  vec3 P = vec3(q.x + uLambda * a.x, a.y, q.y + uLambda * a.z);
  vPlane = q;
  vWorld = P;
  vLod = lod;
  // world -> output clip space (the window of the full frame), perspective-correct
  vec3 rel = vec3(P.x, P.y - uCamH, P.z);
  float cz = max(dot(rel, uCamF), 1e-3);
  vec2 s = vec2(dot(rel, uCamR) / (cz * uTanHalf * uAspect), dot(rel, uCamU) / (cz * uTanHalf));
  vec2 fuv = vec2((s.x + 1.0) * 0.5, (1.0 - s.y) * 0.5);
  vec2 ndc = vec2(2.0 * (fuv.x - uWindow.x) / (uWindow.z - uWindow.x) - 1.0,
                  1.0 - 2.0 * (fuv.y - uWindow.y) / (uWindow.w - uWindow.y));
  gl_Position = vec4(ndc * cz, (2.0 * cz / FAR_DEPTH - 1.0) * cz, cz);
}
`;
