"""The named data layouts (render.layout) and the constants the viewer's GLSL copies by hand."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from stillwave.params import Params
from stillwave.render import layout
from stillwave.render.camera import NO_BOUNDARY, NO_BOUNDARY_LIMIT, Camera

GLSL = Path(__file__).resolve().parents[2] / "src" / "stillwave" / "viewer" / "glsl" / "constants.glsl.js"


def _glsl_const(name: str) -> float:
    m = re.search(rf"const float {name} = ([0-9.+\-*/ ]+);", GLSL.read_text())
    assert m, name
    return float(eval(m.group(1), {"__builtins__": {}}))  # a literal arithmetic expression


def test_hand_copied_glsl_constants_agree_with_python():
    # (the march's water test, MASK_WATER, is generated from Python: tests/viewer/test_mask_rule.py)
    assert _glsl_const("NO_BOUNDARY_LIMIT") == NO_BOUNDARY_LIMIT
    assert 1.0 < NO_BOUNDARY_LIMIT < NO_BOUNDARY


def test_camera_vector_layout():
    cam = Camera.from_params(Params(), 1.5)
    v = cam.packed()
    assert v.shape == (layout.CAM_SIZE,)
    assert v[layout.CAM_HEIGHT] == cam.height and v[layout.CAM_ASPECT] == 1.5
    assert v[layout.CAM_TAN_HALF] == cam.tan_half
    np.testing.assert_array_equal(v[layout.CAM_FX : layout.CAM_FZ + 1], cam.forward)
    np.testing.assert_array_equal(v[layout.CAM_UX : layout.CAM_UZ + 1], cam.up)
    np.testing.assert_array_equal(v[layout.CAM_RX : layout.CAM_RZ + 1], cam.right)
    assert v[layout.CAM_SCALE_U] == 0.5 / (cam.tan_half * 1.5) and v[layout.CAM_SCALE_V] == 0.5 / cam.tan_half


def test_component_and_scratch_channels_are_distinct():
    comps = [layout.TEX, layout.SH, layout.PHOTO, slice(layout.COMP_FRESNEL, layout.COMP_FRESNEL + 1),
             slice(layout.COMP_ALPHA, layout.COMP_ALPHA + 1)]
    used = sorted(i for s in comps for i in range(s.start, s.stop))
    assert used == list(range(layout.N_COMPONENTS))
    fields = [layout.FIELD_DX, layout.FIELD_ETA, layout.FIELD_DZ, layout.FIELD_SX, layout.FIELD_SZ]
    assert sorted(fields) == list(range(layout.N_FIELDS))
    # phases 3-5 keep S_ALPHA while they overwrite the other columns
    late = [layout.S_PX, layout.S_PY, layout.S_PZ, layout.S_RX, layout.S_RY, layout.S_RZ, layout.S_FRESNEL,
            layout.S_TU, layout.S_TV]
    assert len(set(late)) == len(late) and layout.S_ALPHA not in late and max(late) < layout.N_SCRATCH


def test_pyramid_layout():
    nlev, offsets, total = layout.pyramid_layout(8)
    assert nlev == 4 and list(offsets) == [0, 320, 400, 420] and total == 425
