/* The vertex shader of every full-screen pass: one triangle covering the viewport. */
"use strict";
SW_GLSL.fullscreenVS = /* glsl */ `#version 300 es
// one triangle covering the viewport
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
`;
