import math

import numpy as np
import pytest

from stillwave.fit.cuckoo import CuckooSearch, levy_steps, mantegna_sigma, should_terminate, smoothed_energy
from stillwave.fit.evaluator import Evaluator, FunctionProblem


def sphere(u):
    return float(np.sum((u - 0.3) ** 2))


def test_mantegna_sigma_reference_value():
    # Yang's reference code: sigma = 0.6966 for beta = 1.5
    assert mantegna_sigma(1.5) == pytest.approx(0.696574, abs=1e-5)


def test_levy_steps_are_heavy_tailed_and_seeded():
    a = levy_steps(np.random.default_rng(1), (200000,))
    b = levy_steps(np.random.default_rng(1), (200000,))
    np.testing.assert_array_equal(a, b)
    g = np.random.default_rng(2).standard_normal(200000) * a.std()
    # Lévy: far more mass beyond 10 median-absolute-deviations than a Gaussian
    mad = np.median(np.abs(a))
    assert np.mean(np.abs(a) > 10 * mad) > 0.02
    assert np.mean(np.abs(g) > 10 * np.median(np.abs(g))) < 1e-4


def test_smoothed_energy_matches_formula():
    e = np.arange(1.0, 11.0)[::-1]  # 10, 9, ..., 1
    s, k = 4, 7
    want = sum((i - (k - s)) * e[i - 1] for i in range(k - s + 1, k + 1))
    assert smoothed_energy(e, k, s) == pytest.approx(want)
    # E'(k) - E'(k-1) = s E(k) - sum_{i=k-s}^{k-1} E(i) <= 0 for a best-so-far energy
    d = smoothed_energy(e, k, s) - smoothed_energy(e, k - 1, s)
    assert d == pytest.approx(s * e[k - 1] - e[k - s - 1 : k - 1].sum()) and d < 0


def test_termination_as_printed_fires_at_first_defined_iteration():
    e = list(np.linspace(1.0, 0.5, 50))  # still improving fast
    s = 10
    fired = [k for k in range(1, 51) if should_terminate(e[:k], s, 1e-4, "as-printed")]
    assert fired[0] == s + 1
    assert not any(should_terminate(e[:k], s, 1e-4, "abs") for k in range(1, 51))
    flat = e + [0.5] * 30
    assert should_terminate(flat, s, 1e-4, "abs")


def test_lay_compares_with_the_egg_already_in_the_nest():
    nests = np.zeros((3, 2))
    fit = np.array([1.0, 2.0, 3.0])
    eggs = np.ones((3, 2))
    f_eggs = np.array([2.5, 5.0, 0.5])
    CuckooSearch._lay(nests, fit, eggs, f_eggs, targets=np.array([2, 0, 1]))
    # egg 0 (2.5) beats nest 2 (3.0); egg 1 (5.0) loses to nest 0; egg 2 (0.5) beats nest 1
    np.testing.assert_array_equal(fit, [1.0, 0.5, 2.5])


def test_seeded_deterministic_and_counts():
    runs = []
    for _ in range(2):
        ev = Evaluator(FunctionProblem(sphere, 5), max_evals=25 + 55 * 20)
        CuckooSearch().run(ev, np.random.default_rng(3))
        runs.append([(h.evals, h.best) for h in ev.history])
    assert runs[0] == runs[1]
    evals = [e for e, _ in runs[0]]
    assert np.all(np.diff(evals) == 55)  # 25 Lévy + 25 mutation + 5 random eggs per iteration
    best = [b for _, b in runs[0]]
    assert best[-1] < best[0] and all(np.diff(best) <= 0)


def test_converges_on_sphere():
    ev = Evaluator(FunctionProblem(sphere, 5), max_evals=4000)
    CuckooSearch().run(ev, np.random.default_rng(0))
    assert ev.best_f < 1e-2


def test_terminates_by_itself():
    ev = Evaluator(FunctionProblem(sphere, 3), max_evals=200000)
    CuckooSearch(smoothing=20, eps=1e-4).run(ev, np.random.default_rng(0))
    assert ev.terminated and ev.evals < 200000
