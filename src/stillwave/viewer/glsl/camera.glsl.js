/* The camera of the authors' demo (docs/RENDERER.md, "Conventions"; stillwave.render.camera
 * and kernel._ray/_project). World y up, water plane y = 0, camera at (0, h, 0); the photo fills the
 * frame; normalised image coordinates u right, v down. */
"use strict";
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
// vanishing point of a direction -> normalised image coordinates; false behind the camera
bool projectDir(vec3 d, out vec2 uv) {
  float cz = dot(d, uCamF);
  uv = vec2(0.0);
  if (cz <= 1e-9) return false;
  float sx = dot(d, uCamR) / (cz * uTanHalf * uAspect);
  float sy = dot(d, uCamU) / (cz * uTanHalf);
  uv = vec2((sx + 1.0) * 0.5, (1.0 - sy) * 0.5);
  return true;
}
// world point: the direction from the camera at (0, h, 0) to it
bool projectPoint(vec3 p, out vec2 uv) {
  return projectDir(vec3(p.x, p.y - uCamH, p.z), uv);
}
`;
