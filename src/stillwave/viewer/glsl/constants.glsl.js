/* Constants of the viewer's own (the offline kernel's are generated from Python, see
 * common.glsl.js). */
"use strict";
SW_GLSL.constants = /* glsl */ `
const float PI = 3.14159265358979323846;
const float MASK_WATER = 127.5 / 255.0;    // mask >= 128 (of 255) is water in the march
const float NO_BOUNDARY_LIMIT = 2.0;       // boundary map values above this: no wall below
`;
