import numpy as np
import pytest

from stillwave.fit.evaluator import Evaluator, FunctionProblem
from stillwave.fit.optimizers import OPTIMIZERS, make_optimizer


def sphere(u):
    return float(np.sum((u - 0.37) ** 2))


def rastrigin(u):
    x = (u - 0.37) * 10.24
    return float(10 * len(x) + np.sum(x * x - 10 * np.cos(2 * np.pi * x)))


@pytest.mark.parametrize("name", ["cmaes", "de"])
def test_strong_optimizers_solve_sphere(name):
    ev = Evaluator(FunctionProblem(sphere, 7), max_evals=2500)
    x = make_optimizer(name).run(ev, np.random.default_rng(0))
    assert ev.best_f < 1e-4
    np.testing.assert_allclose(x, 0.37, atol=0.02)


@pytest.mark.parametrize("name", sorted(OPTIMIZERS))
def test_budget_seeded_and_better_than_start(name):
    out = []
    for _ in range(2):
        ev = Evaluator(FunctionProblem(rastrigin, 7), max_evals=600)
        make_optimizer(name).run(ev, np.random.default_rng(5))
        out.append((ev.evals, ev.best_f))
        assert 600 <= ev.evals < 600 + 300  # one batch of overshoot at most
        assert np.all(0 <= ev.best_x) and np.all(ev.best_x <= 1)
        # better than start: well under its first iteration's best (measured: 15-56 vs 90-92)
        assert ev.best_f < 0.7 * ev.history[0].best, (name, ev.best_f, ev.history[0].best)
        # and better than 600 uniform draws (53.1): a search, not a sampler (measured 15-44)
        rng = np.random.default_rng(1)
        assert ev.best_f < min(rastrigin(x) for x in rng.random((600, 7))), (name, ev.best_f)
    assert out[0] == out[1]


def test_starts_are_used():
    start = np.full((1, 4), 0.37)
    for name in ["cmaes", "de", "cuckoo"]:
        ev = Evaluator(FunctionProblem(sphere, 4), max_evals=60)
        make_optimizer(name, starts=start).run(ev, np.random.default_rng(0))
        assert ev.best_f < 0.05, name


def test_time_budget():
    ev = Evaluator(FunctionProblem(sphere, 4), max_seconds=0.3)
    make_optimizer("cmaes").run(ev, np.random.default_rng(0))
    assert 0.25 <= ev.seconds < 1.5  # a batch that would overrun by more than half is not started


def test_unknown():
    with pytest.raises(ValueError, match="cmaes"):
        make_optimizer("nope")


def test_cmaes_multistart_runs_each_start_then_the_best():
    # two basins: a shallow one near 0.2 and the deeper one near 0.8
    def two_wells(u):
        return float(min(np.sum((u - 0.2) ** 2) + 0.1, np.sum((u - 0.8) ** 2)))

    starts = np.array([[0.2, 0.2, 0.2], [0.8, 0.8, 0.8]])
    ev = Evaluator(FunctionProblem(two_wells, 3), max_evals=800)
    make_optimizer("cmaes", starts=starts).run(ev, np.random.default_rng(0))
    tags = [h.extra["run"] for h in ev.history]
    assert "start0" in tags and "start1" in tags
    assert ev.best_f < 1e-3 and np.allclose(ev.best_x, 0.8, atol=0.05)


def test_search_problem_has_the_ridge_coordinate():
    from stillwave.fit.search import RIDGE_LOG10, GeometryProblem
    from stillwave.params import GEOMETRY_NAMES, Params

    class _E:  # no rendering needed for the encoding
        pass

    p = GeometryProblem(_E(), Params(), "solve")
    assert p.dim == len(GEOMETRY_NAMES) + 1
    u = p.to_unit(Params(), ridge=0.1)
    assert p.ridge(u) == pytest.approx(0.1)
    assert p.ridge(np.r_[u[:-1], 0.0]) == pytest.approx(10 ** RIDGE_LOG10[0])
    np.testing.assert_allclose(p.to_params(u).to_unit(), Params().to_unit(), atol=1e-12)
    assert GeometryProblem(_E(), Params(), "search").dim == 22
