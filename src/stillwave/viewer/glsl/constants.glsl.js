/* Constants of the viewer's own (the offline kernel's, and MASK_WATER, the water rule
 * stillwave.masks.is_water as mask / 255 >= MASK_WATER, are generated from Python, see
 * common.glsl.js and build.py). */
"use strict";
SW_GLSL.constants = /* glsl */ `
const float PI = 3.14159265358979323846;
const float NO_BOUNDARY_LIMIT = 2.0;       // boundary map values above this: no wall below
`;
