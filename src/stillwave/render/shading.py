"""The shading constants (DESIGN.md's shading), in one place; no numba, so the viewer and the
fit read them without compiling anything.

    R = REFLECT_TEXTURE_WEIGHT T + REFLECT_SH_WEIGHT SH(r),  C = R (F + (1 - F) oc)

SH(r) = sum of the real SH basis of levels 0 and 1 (Y00 = SH_C0, Y1m = SH_C1 * (z, x, y) of r)
times the colour's coefficients; F is the dielectric Fresnel of water (WATER_IOR) or Schlick's
approximation (SCHLICK_F0).
"""

from __future__ import annotations

SH_C0 = 0.28209479177387814  #: 1 / sqrt(4 pi)
SH_C1 = 0.4886025119029199  #: sqrt(3 / (4 pi))
WATER_IOR = 1.333  #: index of refraction of water (the exact dielectric Fresnel)
SCHLICK_F0 = 0.02  #: reflectance at normal incidence of Schlick's approximation (the demo's)
REFLECT_TEXTURE_WEIGHT = 0.8  #: weight of the reflection texture in R
#: Weight of the SH environment in R: 1 - REFLECT_TEXTURE_WEIGHT, written as the literal 0.2 that the
#: Python side (Components.shade, fit.colors) has always used; the kernels compute
#: 1.0 - REFLECT_TEXTURE_WEIGHT (one ulp less in float64), and each keeps its own bits.
REFLECT_SH_WEIGHT = 0.2
