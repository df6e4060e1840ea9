/* Shared GLSL: constants and the camera of the authors' demo (docs/RENDERER.md, "Conventions";
 * stillwave.render.camera and kernel._ray/_project). World y up, water plane y = 0, camera at
 * (0, h, 0); the photo fills the frame; normalised image coordinates u right, v down. */
"use strict";
var SW_GLSL = {};
SW_GLSL.header = /* glsl */ `#version 300 es
precision highp float;
precision highp int;
precision highp sampler2D;
`;
SW_GLSL.constants = /* glsl */ `
const float PI = 3.14159265358979323846;
const float SH_C0 = 0.28209479177387814;   // 1 / sqrt(4 pi)
const float SH_C1 = 0.4886025119029199;    // sqrt(3 / (4 pi))
const float WATER_IOR = 1.333;
const float SCHLICK_F0 = 0.02;
const float REFLECT_TEXTURE_WEIGHT = 0.8;  // R = 0.8 T + 0.2 SH(r)
const float MAX_DISTANCE = 20000.0;        // metres; farther water is left to the photo
const float MIN_REFLECT_Y = 0.02;
const float HORIZON_FADE = 2e-3;
const float FAR_WALL = 1e5;
const float MASK_WATER = 127.5 / 255.0;    // mask >= 128 (of 255) is water in the march
const float NO_BOUNDARY_LIMIT = 2.0;       // boundary map values above this: no wall below
const float MAX_SLOPE = 4.0;
const float MIN_NORMAL_Y = 0.25;
`;
SW_GLSL.camera = /* glsl */ `
uniform float uCamH;      // camera height (m)
uniform float uTanHalf;   // tan(fov / 2)
uniform float uAspect;    // full frame width / height
uniform vec3 uCamF;       // forward
uniform vec3 uCamU;       // up
uniform vec3 uCamR;       // right

vec3 camRay(vec2 uv) {
  float a = (2.0 * uv.x - 1.0) * uTanHalf * uAspect;
  float b = (1.0 - 2.0 * uv.y) * uTanHalf;
  return normalize(uCamF + a * uCamR + b * uCamU);
}
// world point -> normalised image coordinates; false behind the camera
bool projectPoint(vec3 p, out vec2 uv) {
  vec3 rel = vec3(p.x, p.y - uCamH, p.z);
  float cz = dot(rel, uCamF);
  uv = vec2(0.0);
  if (cz <= 1e-9) return false;
  float sx = dot(rel, uCamR) / (cz * uTanHalf * uAspect);
  float sy = dot(rel, uCamU) / (cz * uTanHalf);
  uv = vec2((sx + 1.0) * 0.5, (1.0 - sy) * 0.5);
  return true;
}
// vanishing point of a direction
bool projectDir(vec3 d, out vec2 uv) {
  float cz = dot(d, uCamF);
  uv = vec2(0.0);
  if (cz <= 1e-9) return false;
  float sx = dot(d, uCamR) / (cz * uTanHalf * uAspect);
  float sy = dot(d, uCamU) / (cz * uTanHalf);
  uv = vec2((sx + 1.0) * 0.5, (1.0 - sy) * 0.5);
  return true;
}
`;
SW_GLSL.fullscreenVS = /* glsl */ `#version 300 es
// one triangle covering the viewport
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
`;
