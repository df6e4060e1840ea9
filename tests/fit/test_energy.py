import numpy as np
import pytest

from stillwave.errors import NoWaterError
from stillwave.fit.colors import color_stats, solve_colors
from stillwave.fit.energy import Energy, water_window
from stillwave.fit.synthetic import TRUTH_SEED, TRUTH_TIME
from stillwave.params import Params

from .conftest import TRUTH


def test_water_window():
    m = np.zeros((10, 20), np.uint8)
    m[4:9, 5:15] = 255
    assert water_window(m) == (5 / 20, 4 / 10, 15 / 20, 9 / 10)
    with pytest.raises(NoWaterError):
        water_window(np.zeros((4, 4), np.uint8))


def test_energy_deterministic_and_terms(synth, backbone):
    e = Energy(synth[0], "cheap", backbone=backbone)
    a = e([TRUTH, Params()])
    b = e([TRUTH, Params()])
    np.testing.assert_array_equal(a.energy, b.energy)
    np.testing.assert_allclose(a.energy, a.dists + a.hist + e.detail_weight * a.detail)
    assert e.target.shape == (128, 128, 3)


def test_truth_with_its_own_waves_scores_near_zero(synth, backbone):
    # the photo is 96 x 72, so the crop is upsampled and never matches exactly
    e = Energy(synth[0], "full", backbone=backbone, seed=TRUTH_SEED, time=TRUTH_TIME)
    e.settings = type(e.settings)(grid=128, seed=TRUTH_SEED)  # the synthetic photo's FFT grid
    same = e([TRUTH]).energy[0]
    other = e([TRUTH.replace(windspeed=25.0, height=40.0), TRUTH.replace(angle=60.0)]).energy
    assert same < 0.2 and np.all(same < other / 2)


@pytest.fixture(scope="module")
def synth_large():
    """The same scene at 384 x 288: its water crop is downsampled to the energy's 128², not upsampled."""
    from stillwave.fit.synthetic import procedural_backdrop, synthetic_scene

    return synthetic_scene(TRUTH, procedural_backdrop(384, 288, 1), grid=128)


def test_truth_beats_its_neighbours_and_other_waves(synth_large, backbone):
    # what "near zero" must mean to be able to fail: the truth with its own waves well
    # under the truth with other waves (measured 0.071 vs 0.259), and under a 1 degree error in the
    # camera's angle (0.126) or 10% in the wind (0.166); < 0.2 alone would accept other waves
    def energy(seed):
        e = Energy(synth_large[0], "full", backbone=backbone, seed=seed, time=TRUTH_TIME)
        e.settings = type(e.settings)(grid=128, seed=seed)
        return e

    e = energy(TRUTH_SEED)
    same, angle, wind = e([TRUTH, TRUTH.replace(angle=TRUTH.angle - 1.0), TRUTH.replace(windspeed=TRUTH.windspeed * 1.1)]).energy
    other_waves = energy(TRUTH_SEED + 1)([TRUTH]).energy[0]
    assert same < 0.1
    assert same < 0.5 * other_waves
    assert same < angle and same < wind


def test_colour_solve_reproduces_the_image(synth, backbone):
    from stillwave.render import render_components

    e = Energy(synth[0], "cheap", backbone=backbone)
    comp = render_components(e.images, TRUTH, e.time, size=(128, 128), window=e.window, settings=e.settings)
    target = comp.shade(TRUTH)
    solved = solve_colors(color_stats(comp, target), Params().replace(**{n: getattr(TRUTH, n) for n in ("windspeed",)}))
    err = np.abs(comp.shade(solved) - target)[comp.alpha > 0.5].mean()
    assert err < 2 / 255
    # the numbers themselves are not identifiable from one view (Y00, Y1(z), Y1(y) and the water
    # colour trade off), the image is: that is what the energy sees
    assert np.abs(solved.water_color - TRUTH.water_color).max() < 0.15


def test_solved_energy_beats_wrong_colours(synth, backbone):
    e = Energy(synth[0], "cheap", backbone=backbone)
    wrong = TRUTH.with_colors([0.6, 0.1, 0.1], np.array([[0.3, 0.3, 0.3], [0, 0, 0], [0, 0, 0], [0, 0, 0]]))
    frames, solved = e.render_solved([wrong])
    assert e.score(frames).energy[0] < e([wrong]).energy[0]
    assert solved[0].windspeed == wrong.windspeed


def test_bounded_lstsq_matches_scipy():
    from scipy.optimize import lsq_linear

    from stillwave.fit.colors import _bounded_lstsq

    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.normal(size=(30, 4))
        b = rng.normal(size=30) * 3
        lo, hi = np.array([0, -1, -1, -1.0]), np.array([2, 1, 1, 1.0])
        ref = lsq_linear(a, b, bounds=(lo, hi), method="bvls")
        x = _bounded_lstsq(a, b, lo, hi)
        assert np.all(x >= lo) and np.all(x <= hi)
        assert np.sum((a @ x - b) ** 2) <= 2 * ref.cost + 1e-9


def test_full_energy_is_float32_and_refine_energy_close_to_it(synth, backbone):
    full = Energy(synth[0], "full", backbone=backbone)
    assert full.dists.precision == "fp32" and "bf16" not in full.metric_name
    fb = Energy(synth[0], "full-bf16", backbone=backbone)
    ps = [TRUTH, TRUTH.replace(windspeed=15.0)]
    np.testing.assert_allclose(fb(ps).energy, full(ps).energy, atol=3e-3)


def test_refinement_phase(synth, backbone):
    from stillwave.fit.search import estimate_params
    from stillwave.fit.settings import FitSettings

    cfg = FitSettings(budget_seconds=None, max_evals=40, refine_evals=12, refine_pop=6, screen=8, seed=3)
    r = estimate_params(synth[0], cfg, backbone=backbone)
    # seeded: the same evaluation budget gives the same result (bf16 energies included)
    again = estimate_params(synth[0], cfg, backbone=backbone)
    assert again.params == r.params and again.energy == r.energy and again.refine_energy == r.refine_energy
    assert r.refine_evals >= 12 and r.evals >= 40 + 12 and r.refine_energy is not None
    tagged = [h for h in r.history if h.extra.get("energy") == "full-bf16"]
    assert tagged and tagged[0].evals > max(h.evals for h in r.history if "energy" not in h.extra)
    # the final full energy is at most the best refined candidate's, up to bf16 rounding
    assert r.energy <= r.refine_energy + 3e-3
    # the paper's cuckoo search has no refinement
    rc = estimate_params(synth[0], FitSettings(optimizer="cuckoo", budget_seconds=None, max_evals=55, seed=3, final_energy=None),
                         backbone=backbone)
    assert rc.refine_evals == 0 and rc.refine_energy is None


def test_block_statistics_fast_path_matches_the_general_one(synth, backbone):
    from stillwave.fit import colors
    from stillwave.render import render_components

    e = Energy(synth[0], "cheap", backbone=backbone)
    comp = render_components(e.images, TRUTH, e.time, size=(128, 128), window=e.window, settings=e.settings)
    fast = color_stats(comp, blocks=8)
    # the general path (sizes not divisible by the block count) on the same pixels
    m, w = colors._block_mean(np.concatenate([comp.tex * comp.fresnel[..., None], comp.tex * (1 - comp.fresnel[..., None]),
                                              comp.sh_basis * comp.fresnel[..., None],
                                              comp.sh_basis * (1 - comp.fresnel[..., None]), comp.photo], -1), comp.alpha, 8)
    np.testing.assert_allclose(fast.weight, w, rtol=1e-6)
    for got, sl in ((fast.tf, slice(0, 3)), (fast.t1f, slice(3, 6)), (fast.fy, slice(6, 10)), (fast.f1y, slice(10, 14)),
                    (fast.target, slice(14, 17))):
        np.testing.assert_allclose(got, m[:, sl], atol=2e-6)


def test_batched_colour_solve_equals_one_set_at_a_time(synth, backbone):
    """render_solved (one kernel call per chunk, numba block sums and shading) gives what
    render_components + color_stats + solve_colors + Components.shade give set by set."""
    from stillwave.fit import colors
    from stillwave.fit import energy as energy_mod
    from stillwave.fit.colors import color_stats_batch
    from stillwave.render import components_array, render_components

    e = Energy(synth[0], "cheap", backbone=backbone)
    rng = np.random.default_rng(2)
    ps = [TRUTH] + [Params.from_unit(rng.random(22)) for _ in range(4)]
    s = e.variant.size
    target = e.target.astype(np.float32) / 255.0
    old_chunk = energy_mod.SOLVE_CHUNK
    energy_mod.SOLVE_CHUNK = 2  # chunks of 2, 2, 1
    try:
        frames, solved = e.render_solved(ps)
    finally:
        energy_mod.SOLVE_CHUNK = old_chunk
    comps = components_array(e.images, ps, e.time, size=(s, s), window=e.window, settings=e.settings)
    for k, p in enumerate(ps):
        comp = render_components(e.images, p, e.time, size=(s, s), window=e.window, settings=e.settings)
        np.testing.assert_array_equal(comps[k, ..., 0:3], comp.tex)
        # the numpy reference (the general path), not color_stats, which now uses the same code
        want, got = colors._color_stats_general(comp, target, 8), color_stats_batch(comps[k : k + 1], target)[0]
        for name in ("tf", "t1f", "fy", "f1y", "target", "weight"):
            np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-5, atol=1e-6)
        q = solve_colors(want, p, ridge=energy_mod.DEFAULT_RIDGE)
        np.testing.assert_allclose(solved[k].to_unit(), q.to_unit(), atol=1e-4)
        ref = np.clip(np.rint(comp.shade(q) * 255.0), 0, 255).astype(np.uint8)
        assert np.abs(frames[k].astype(int) - ref).max() <= 1


def test_compiled_colour_solve_equals_the_numpy_reference(synth, backbone):
    from stillwave.fit.colors import color_stats_batch
    from stillwave.render import components_array

    e = Energy(synth[0], "cheap", backbone=backbone)
    rng = np.random.default_rng(4)
    ps = [Params.from_unit(rng.random(22)) for _ in range(8)]
    s = e.variant.size
    comps = components_array(e.images, ps, e.time, size=(s, s), window=e.window, settings=e.settings)
    stats = color_stats_batch(comps, e.target.astype(np.float32) / 255.0)
    for ridge in (1e-3, 0.1, 3.0):
        for p, st in zip(ps, stats):
            want = solve_colors(st, p, ridge=ridge, compiled=False).to_unit()
            np.testing.assert_allclose(solve_colors(st, p, ridge=ridge).to_unit(), want, atol=1e-10)
