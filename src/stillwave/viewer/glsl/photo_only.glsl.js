/* The background under the projected grid: the photo where the mesh does not reach. */
"use strict";
SW_GLSL.photoOnly = /* glsl */ `
#include <camera>
#include <precomputeCommon>
// the background under the projected grid: the photo (pixels the grid does not cover)
uniform sampler2D uPhoto0;
uniform sampler2D uPhoto1;
uniform float uBlend;
out vec4 outColor;
void main() {
  ivec2 pix = ivec2(int(gl_FragCoord.x), int(uOutSize.y) - 1 - int(gl_FragCoord.y));
  vec2 uv = pixelUV(vec2(pix) + 0.5);
  outColor = vec4(mix(texture(uPhoto0, uv).rgb, texture(uPhoto1, uv).rgb, uBlend), 1.0);
}
`;
