/* Shading (paper §5; docs/RENDERER.md "Shading"; stillwave.render.kernel.shade_frames):
 * R = 0.8 T + 0.2 SH(r), C = R (F + (1 - F) oc); real SH levels 0 and 1 in the order Y00,
 * Y1(z), Y1(x), Y1(y); display-referred sRGB values. */
"use strict";
SW_GLSL.shading = /* glsl */ `
#include <constants>
uniform vec3 uSH[4];      // rows Y00, Y1(z), Y1(x), Y1(y); RGB
uniform vec3 uOC;         // water (refraction) colour
uniform int uFresnel;     // 0 dielectric, 1 Schlick

vec3 shRadiance(vec3 r) {
  return SH_C0 * uSH[0] + SH_C1 * (r.z * uSH[1] + r.x * uSH[2] + r.y * uSH[3]);
}
// Lambertian SH irradiance / pi (zonal factors 1 and 2/3): inserted objects (paper §6)
vec3 shDiffuse(vec3 n) {
  return SH_C0 * uSH[0] + (2.0 / 3.0) * SH_C1 * (n.z * uSH[1] + n.x * uSH[2] + n.y * uSH[3]);
}
float fresnelTerm(float cosI) {
  float c = clamp(cosI, 0.0, 1.0);
  if (uFresnel == 1) return SCHLICK_F0 + (1.0 - SCHLICK_F0) * pow(1.0 - c, 5.0);
  float n = WATER_IOR;
  float s2 = (1.0 - c * c) / (n * n);
  if (s2 >= 1.0) return 1.0;
  float ct = sqrt(1.0 - s2);
  float rs = (c - n * ct) / (c + n * ct);
  float rp = (n * c - ct) / (n * c + ct);
  return 0.5 * (rs * rs + rp * rp);
}
`;
