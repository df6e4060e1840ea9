/* Objects on the water (paper §6 "Applications", Fig. 9a): beach balls riding the waves, found
 * by the camera, reflection and refraction rays, shaded with the scene's SH light. */
"use strict";
// the most balls the shader holds (its uBalls / uBallColor arrays); the page reads it from here
SW_GLSL.MAX_BALLS = 8;
SW_GLSL.balls = /* glsl */ `
#include <constants>
#include <surface>
#include <shading>
const int MAX_BALLS = ${SW_GLSL.MAX_BALLS};
const float BALL_FLOAT = 0.5;        // the centre floats this many radii above the local surface
const float BALL_GORES = 6.0;        // coloured / white panels of a beach ball
const float BALL_CAP = 0.92;         // |n.y| (the ball's frame) above this: the white caps
const float BALL_WHITE = 0.92;       // albedo of the white panels
const float UNDERWATER_LENGTH = 1.5; // m: refracted light from a submerged ball fades over this
uniform int uBallCount;
uniform int uBallRefraction;        // 1: balls are seen through the water too
uniform int uBallReflection;        // 1: balls are seen in the reflection
uniform vec4 uBalls[MAX_BALLS];      // anchor x, anchor z (water plane), radius, unused
uniform vec3 uBallColor[MAX_BALLS];

// the ball's centre at this time: carried by the surface displacement, floating on eta
vec3 ballCentre(int i) {
  vec4 a; float b;
  vec2 anchor = uBalls[i].xy;
  sampleSurface(anchor, 0.0, a, b);
  return vec3(anchor.x + uLambda * a.x, a.y + BALL_FLOAT * uBalls[i].z, anchor.y + uLambda * a.z);
}
// nearest hit of the ray o + t d (t > tmin) with any ball: t (or -1), ball index, centre
float hitBalls(vec3 o, vec3 d, float tmin, out int which, out vec3 centre) {
  float best = -1.0;
  which = -1;
  centre = vec3(0.0);
  for (int i = 0; i < MAX_BALLS; i++) {
    if (i >= uBallCount) break;
    vec3 c = ballCentre(i);
    float rad = uBalls[i].z;
    vec3 oc = o - c;
    float bq = dot(oc, d);
    float cq = dot(oc, oc) - rad * rad;
    float disc = bq * bq - cq;
    if (disc < 0.0) continue;
    float sq = sqrt(disc);
    float t = -bq - sq;
    if (t <= tmin) t = -bq + sq;
    if (t > tmin && (best < 0.0 || t < best)) { best = t; which = i; centre = c; }
  }
  return best;
}
// the ball's up axis: the surface normal at its anchor (the ball tilts with the slope)
vec3 ballUp(int i) {
  vec4 a; float b;
  sampleSurface(uBalls[i].xy, 0.0, a, b);
  return vec3(-a.w, 1.0, -b) / sqrt(a.w * a.w + 1.0 + b * b);
}
// striped albedo in the ball's tilted frame times the SH irradiance at the world normal
// (stillwave.render.kernel._ball_shade, the same arithmetic)
vec3 ballShade(int i, vec3 centre, vec3 pos) {
  vec3 n = normalize(pos - centre);
  vec3 up = ballUp(i);
  // the rotation taking up to +y (Rodrigues, k = up x y)
  float kv = (up.x * n.z - up.z * n.x) / (1.0 + up.y);
  vec3 l = vec3(n.x * up.y - up.x * n.y - up.z * kv, n.y * up.y + up.x * n.x + up.z * n.z,
                n.z * up.y - up.z * n.y + up.x * kv);
  float gore = floor((atan(l.z, l.x) + PI) / (2.0 * PI) * BALL_GORES);
  bool white = mod(gore, 2.0) > 0.5 || abs(l.y) > BALL_CAP;
  vec3 albedo = white ? vec3(BALL_WHITE) : uBallColor[i];
  return clamp(albedo * shDiffuse(n), 0.0, 1.0);
}
`;
