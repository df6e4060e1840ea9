/* Tessendorf's FFT ocean (paper §5), step 4: the box-filtered mip pyramid
 * (stillwave.render.ocean._mips), so far water is filtered, not aliased. */
"use strict";
SW_GLSL.downsample = /* glsl */ `
// next mip level: the mean of 2x2 texels (the base level is bound as level 0)
uniform sampler2D uSrcA;
uniform sampler2D uSrcB;
layout(location = 0) out vec4 outA;
layout(location = 1) out vec4 outB;
void main() {
  ivec2 c = 2 * ivec2(gl_FragCoord.xy);
  outA = 0.25 * (texelFetch(uSrcA, c, 0) + texelFetch(uSrcA, c + ivec2(1, 0), 0)
               + texelFetch(uSrcA, c + ivec2(0, 1), 0) + texelFetch(uSrcA, c + ivec2(1, 1), 0));
  outB = 0.25 * (texelFetch(uSrcB, c, 0) + texelFetch(uSrcB, c + ivec2(1, 0), 0)
               + texelFetch(uSrcB, c + ivec2(0, 1), 0) + texelFetch(uSrcB, c + ivec2(1, 1), 0));
}
`;
