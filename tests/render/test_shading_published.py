"""The shading formula and water's Fresnel reflectance against numbers written here from their
definitions, not read from stillwave.render.shading (a wrong 0.8 / 0.2 or 1.333 there fails here):

    C = R (F + (1 - F) oc),  R = 0.8 T + 0.2 SH(r)   (paper §5, the authors' demo)

SH(r) with only the level-0 coefficient is Y00 sh0, Y00 = 1 / sqrt(4 pi); F is the unpolarised
Fresnel reflectance of a dielectric of index n = 1.333 (water), from the Fresnel equations.
On flat water (amplitude 0) the normal is straight up, so F depends on the view ray only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stillwave.params import Params
from stillwave.render import RenderSettings, SceneImages, render_components, render_frame
from stillwave.render.camera import Camera

P = Params(windspeed=6.0, winddir=60.0, choppiness=1.0, height=6.0, angle=86.0, fov=55.0, patch_size=256.0)
FLAT = RenderSettings(grid=64, amplitude=0.0)
Y00 = 1.0 / math.sqrt(4.0 * math.pi)


def _fresnel_water(cos_i: float, n: float = 1.333) -> float:
    sin_t = math.sqrt(max(0.0, 1.0 - cos_i * cos_i)) / n
    cos_t = math.sqrt(1.0 - sin_t * sin_t)
    rs = (cos_i - n * cos_t) / (cos_i + n * cos_t)
    rp = (n * cos_i - cos_t) / (n * cos_i + cos_t)
    return 0.5 * (rs * rs + rp * rp)


@pytest.fixture(scope="module")
def scene(make_synthetic_scene):
    photo, mask, refl = make_synthetic_scene(128, 80, shore=0.45)
    return SceneImages.from_arrays(photo, mask, refl)


def _colours(p: Params, oc: float, sh0: float) -> Params:
    sh = {f"sh{l}_{c}": 0.0 for l in ("0", "1x", "1y", "1z") for c in "rgb"}
    sh.update({f"sh0_{c}": sh0 for c in "rgb"})
    return p.replace(oc_r=oc, oc_g=oc, oc_b=oc, **sh)


@pytest.mark.parametrize("sh0", [0.0, 2.0])
def test_reflection_is_0_8_texture_plus_0_2_sky(scene, sh0):
    # oc = 1: F + (1 - F) oc = 1, so C = R = 0.8 T + 0.2 Y00 sh0 exactly
    p = _colours(P, 1.0, sh0)
    c = render_components(scene, p, 0.0, size=scene.size, settings=FLAT)
    water = scene.mask >= 255
    want = np.clip(0.8 * c.tex + 0.2 * Y00 * sh0, 0.0, 1.0)
    # the Python shading (the fit's colour solve) and the kernel (the video) both
    np.testing.assert_allclose(c.shade(p)[water], want[water], atol=1e-5)
    img = render_frame(scene, p, 0.0, settings=FLAT)
    assert np.abs(img[water].astype(float) - np.round(want[water] * 255)).max() <= 1.0
    # the texture term is visible at this precision: 0.7 T would be off by > 5 levels on most water
    assert np.mean(0.1 * c.tex[water] * 255 > 5) > 0.5


def test_fresnel_is_waters_at_every_view_angle(scene):
    c = render_components(scene, P, 0.0, size=scene.size, settings=FLAT)
    water = scene.mask >= 255
    cam = Camera.from_params(P, scene.aspect)
    h, w = scene.size[1], scene.size[0]
    v = (np.arange(h) + 0.5) / h
    checked = 0
    for x in (10, 64, 117):
        d = cam.rays(np.full_like(v, (x + 0.5) / w), v)
        for k in np.where(water[:, x])[0]:
            cos_i = -d[k, 1] / np.linalg.norm(d[k])
            assert c.fresnel[k, x] == pytest.approx(_fresnel_water(cos_i), rel=2e-4, abs=1e-6), (k, x)
            checked += 1
    assert checked > 60
    # and the colour: oc = 0, no sky: C = 0.8 T F
    p = _colours(P, 0.0, 0.0)
    c0 = render_components(scene, p, 0.0, size=scene.size, settings=FLAT)
    np.testing.assert_allclose(c0.shade(p)[water], (0.8 * c0.tex * c0.fresnel[..., None])[water], atol=1e-6)


def test_the_fresnel_reference_sees_a_wrong_index():
    # F at 80 degrees from the normal moves by > 2% when n does by 5%: the 2e-4 above can see it
    c = math.cos(math.radians(80))
    assert abs(_fresnel_water(c, 1.333 * 1.05) / _fresnel_water(c) - 1) > 0.02
    assert _fresnel_water(1.0) == pytest.approx((0.333 / 2.333) ** 2)
