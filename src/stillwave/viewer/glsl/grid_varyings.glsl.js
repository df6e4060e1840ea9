/* The projected grid's interpolated surface, as the frame shader receives it (paper §5;
 * Johanson 2004). */
"use strict";
SW_GLSL.gridVaryings = /* glsl */ `
in vec2 vPlane;
in vec3 vWorld;
in float vLod;
`;
