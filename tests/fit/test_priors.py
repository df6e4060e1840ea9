"""The search box, the horizon prior, the FFT-grid override and the detail term."""

import numpy as np
import pytest

from stillwave.fit.energy import VARIANTS, detail_term, energy_variant, gradient_means
from stillwave.fit.priors import HORIZON_OFFSET, SEARCH_RANGES, clip_to_ranges, horizon_penalty, open_water_top
from stillwave.errors import InputError
from stillwave.fit.search import GeometryProblem, problem_box
from stillwave.fit.settings import FitSettings
from stillwave.params import Params


def test_ranges_map_the_unit_cube_onto_the_box():
    g = GeometryProblem(None, Params(), ranges=SEARCH_RANGES["authors"])
    lo, hi = g.to_params(np.zeros(8)), g.to_params(np.ones(8))
    assert (lo.height, lo.angle, lo.fov) == pytest.approx((15.0, 65.0, 45.0))
    assert (hi.height, hi.angle, hi.fov) == pytest.approx((75.0, 105.0, 70.0))
    p = Params(height=40.0, angle=80.0, fov=50.0)
    assert g.to_params(g.to_unit(p)).height == pytest.approx(40.0)
    box = problem_box(g)
    assert set(box) == set(SEARCH_RANGES["authors"])
    for k, (a, b) in SEARCH_RANGES["authors"].items():
        assert box[k] == pytest.approx((a, b))


def test_full_ranges_are_the_old_mapping():
    g = GeometryProblem(None, Params())
    x = np.linspace(0.05, 0.95, 8)
    u = Params().to_unit()
    from stillwave.fit.search import _GEOM_IDX

    u[_GEOM_IDX] = x[:7]
    np.testing.assert_allclose(g.to_params(x).to_unit(), Params.from_unit(u).to_unit())
    assert problem_box(g) == {}
    assert FitSettings().box == {} and FitSettings(ranges="authors").box == SEARCH_RANGES["authors"]
    with pytest.raises(InputError):
        FitSettings(ranges="nope")


def test_clip_to_ranges():
    p = clip_to_ranges(Params(height=8.0, fov=60.0), SEARCH_RANGES["authors"])
    assert p.height == 15.0 and p.fov == 60.0


def test_open_water_top():
    sea = np.zeros((100, 200), np.uint8)
    sea[40:] = 255
    assert open_water_top(sea) == pytest.approx(0.40 - HORIZON_OFFSET)
    stream = np.zeros((100, 200), np.uint8)
    stream[50:, 60:140] = 255  # does not reach the frame's sides
    assert open_water_top(stream) is None
    slope = np.zeros((100, 200), np.uint8)
    for x in range(200):
        slope[20 + x // 4 :, x] = 255  # a 50 %-of-the-height slant: a shore, not a horizon
    assert open_water_top(slope) is None


def test_horizon_penalty():
    from stillwave.render import horizon_v

    p = Params(angle=90.0, fov=50.0)
    assert horizon_v(p) == pytest.approx(0.5)
    assert horizon_penalty(p, None) == 0.0
    assert horizon_penalty(p, 0.505, 5.0) == 0.0
    assert horizon_penalty(p, 0.6, 5.0) == pytest.approx(5.0 * (0.1 - 0.01))


def test_energy_variant_grid():
    assert energy_variant("cheap") is VARIANTS["cheap"]
    v = energy_variant("full", 512)
    assert v.grid == 512 and v.name == "full@g512" and v.size == VARIANTS["full"].size


def test_detail_term_sees_smoothing():
    rng = np.random.default_rng(0)
    img = (rng.random((1, 64, 64, 3)) * 255).astype(np.uint8)
    water = np.ones((64, 64), bool)
    g = gradient_means(img, water)
    assert g.shape == (1, 3) and (g > 0).all()
    assert detail_term(g, g[0]) == pytest.approx([0.0], abs=1e-12)
    flat = np.full_like(img, 128)
    smooth = np.repeat(np.repeat(img[:, ::4, ::4], 4, axis=1), 4, axis=2)
    d = detail_term(gradient_means(np.concatenate([img, smooth, flat]), water), g[0])
    assert d[0] == pytest.approx(0.0, abs=1e-6) and 0.1 < d[1] < d[2]


@pytest.mark.parametrize("ranges", [None, "authors"])
def test_the_horizon_cap_is_part_of_the_parametrisation(ranges):
    """Every candidate's horizon lies at or above the cap (the water's top edge): no point of
    the unit cube maps below it, and to_unit inverts to_params."""
    from stillwave.fit.priors import max_pitch, water_top
    from stillwave.render.camera import horizon_v

    box = None if ranges is None else SEARCH_RANGES[ranges]
    g = GeometryProblem(None, Params(), ranges=box, horizon_cap=0.35)
    rng = np.random.default_rng(1)
    highest = []
    for x in rng.random((500, g.dim)):
        p = g.to_params(x)
        assert horizon_v(p) <= 0.35 + 1e-9
        highest.append(horizon_v(p))
        back = g.to_params(g.to_unit(p, ridge=g.ridge(x)))
        assert (back.angle, back.fov, back.height) == pytest.approx((p.angle, p.fov, p.height), abs=1e-6)
    assert max(highest) > 0.3  # the cap bounds the search, it does not push it far from the edge
    # the cap's arithmetic, and a start below it is lifted to it
    assert horizon_v(Params(angle=max_pitch(60.0, 0.35), fov=60.0)) == pytest.approx(0.35)
    low = Params(angle=100.0, fov=60.0)
    assert horizon_v(g.allowed(low)) == pytest.approx(0.35) and g.allowed(Params(angle=70.0)).angle == 70.0
    mask = np.zeros((100, 400), np.uint8)
    mask[40:] = 255
    mask[5, 3] = 255  # a stray wet pixel is no edge
    assert water_top(mask) == pytest.approx(0.4) and water_top(np.zeros((4, 4), np.uint8)) is None
