"""The renderer's data layouts, named once: what each index of its flat arrays holds.

Plain module-level ints: numba freezes them into the kernels as constants (the same code as
literal indices), and the Python side (frames, fit.colors, fit.energy) reads the same names.
"""

from __future__ import annotations

import math

import numpy as np

# --- the camera vector (Camera.packed), (CAM_SIZE,) float64 --------------------------------
CAM_HEIGHT = 0  #: camera height above the water plane (m)
CAM_TAN_HALF = 1  #: tan(fov / 2)
CAM_ASPECT = 2  #: frame width / height
CAM_FX, CAM_FY, CAM_FZ = 3, 4, 5  #: forward
CAM_UX, CAM_UY, CAM_UZ = 6, 7, 8  #: up
CAM_RX, CAM_RY, CAM_RZ = 9, 10, 11  #: right
CAM_SCALE_U = 12  #: 0.5 / (tan_half * aspect): projection scale of u (it multiplies)
CAM_SCALE_V = 13  #: 0.5 / tan_half: projection scale of v
CAM_SIZE = 14

# --- the surface fields of each pyramid texel (ocean), N_FIELDS float32 ----------------------
FIELD_DX = 0  #: horizontal displacement x (m, without choppiness)
FIELD_ETA = 1  #: height (m)
FIELD_DZ = 2  #: horizontal displacement z
FIELD_SX = 3  #: effective slope x of the displaced surface (choppiness included)
FIELD_SZ = 4  #: effective slope z
N_FIELDS = 5

# --- the shading components of a pixel (components_array), N_COMPONENTS float32 --------------
COMP_TEX = 0  #: 3 channels: reflection texture sample T (RGB in [0, 1])
COMP_SH = 3  #: 4 channels: SH basis Y00, Y1(z), Y1(x), Y1(y) at the reflected ray
COMP_FRESNEL = 7  #: Fresnel reflectance F
COMP_ALPHA = 8  #: water opacity
COMP_PHOTO = 9  #: 3 channels: the photo (RGB in [0, 1])
N_COMPONENTS = 12
N_SH = 4  #: SH coefficients per colour channel (levels 0 and 1)
#: The same channels as slices, for the Python side.
TEX = slice(COMP_TEX, COMP_TEX + 3)
SH = slice(COMP_SH, COMP_SH + N_SH)
PHOTO = slice(COMP_PHOTO, COMP_PHOTO + 3)

# --- the backdrop (kernel.sample_backdrop), (H, W, 4) float32: photo RGB, then --------------
BACKDROP_ALPHA = 3  #: the water opacity (the mask resampled, in [0, 1])

# --- the kernel's per-pixel scratch columns (kernel._shade_row), N_SCRATCH float64 -----------
# phases 1-2: the view ray, its mip level, opacity and the fixed-point plane point
S_DX, S_DY, S_DZ = 0, 1, 2  #: unit view ray
S_INV_DY = 3  #: -1 / dy
S_LOD = 4  #: mip level (footprint)
S_ALPHA = 5  #: water opacity (horizon fade included)
S_X, S_Z = 6, 7  #: plane point of the intersection's fixed-point iteration
# phases 3-5 reuse the columns: surface point, reflected ray, Fresnel, texture coordinates
S_PX, S_PY, S_PZ = 0, 1, 2  #: surface point P
S_RX, S_RY, S_RZ = 3, 4, 6  #: unit reflected ray (column 5 still holds S_ALPHA)
S_FRESNEL = 7
S_TU, S_TV = 8, 9  #: reflection texture coordinates (phase 4 with balls: S_TU < 0 marks a ball in the
#: reflection, index -1 - S_TU, at distance S_TV along the reflected ray)
# the balls (render.balls), kept from phase 1 / 3 to phase 5: nearest hit distance (-1: none), index
S_BALL_T, S_BALL_I = 10, 11  #: the ball seen directly along the view ray
S_REFR_W = 12  #: weight exp(-t / UNDERWATER_LENGTH) of the ball seen along the refracted ray (0: none)
S_REFR_R, S_REFR_G, S_REFR_B = 13, 14, 15  #: its colour
N_SCRATCH = 12  #: columns per pixel without balls (10 used; a 256-pixel row's 24 KB stay in L1)
N_SCRATCH_BALLS = 16  #: columns per pixel of a frame with balls (all used)

# --- a ball's state in one frame (kernel.ball_states), BALL_SIZE float64 ----------------------
BALL_X, BALL_Y, BALL_Z = 0, 1, 2  #: centre (m)
BALL_R = 3  #: radius (m); 0: not in this frame
BALL_CR, BALL_CG, BALL_CB = 4, 5, 6  #: colour of the coloured gores, [0, 1]
BALL_NX, BALL_NY, BALL_NZ = 7, 8, 9  #: its up axis: the surface normal at the anchor (the tilt)
BALL_SIZE = 10


# --- the flat pyramid buffer -----------------------------------------------------------------
def pyramid_layout(grid: int) -> tuple[int, np.ndarray, int]:
    """(levels, offsets (levels,) int64, total floats) of the flat pyramid buffer: level l is a
    (grid >> l, grid >> l, N_FIELDS) block at offsets[l], texel (iz, ix) at
    offsets[l] + (iz * (grid >> l) + ix) * N_FIELDS."""
    if grid < 2 or grid & (grid - 1):
        raise ValueError(f"grid must be a power of two >= 2, got {grid}")
    nlev = int(math.log2(grid)) + 1
    offsets = np.zeros(nlev, dtype=np.int64)
    total = 0
    for lev in range(nlev):
        offsets[lev] = total
        total += (grid >> lev) ** 2 * N_FIELDS
    return nlev, offsets, total
