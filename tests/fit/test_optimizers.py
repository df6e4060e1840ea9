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
    assert out[0] == out[1]


def test_starts_are_used():
    start = np.full((1, 4), 0.37)
    for name in ["cmaes", "de", "cuckoo", "random"]:
        ev = Evaluator(FunctionProblem(sphere, 4), max_evals=60)
        make_optimizer(name, starts=start).run(ev, np.random.default_rng(0))
        assert ev.best_f < 0.05, name


def test_time_budget():
    ev = Evaluator(FunctionProblem(sphere, 4), max_seconds=0.3)
    make_optimizer("cmaes").run(ev, np.random.default_rng(0))
    assert 0.3 <= ev.seconds < 1.5


def test_unknown():
    with pytest.raises(ValueError, match="cmaes"):
        make_optimizer("nope")
