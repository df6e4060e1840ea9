"""The paper's cuckoo search (§4.2, supplemental "Parallelized Cuckoo Search"), kept faithful.

Yang & Deb's cuckoo search as the paper describes it: 25 nests; per iteration a Lévy-flight egg
from every nest (Mantegna's method, beta = 1.5) laid in a random nest, a mutation egg per nest,
and the 5 worst nests replaced by random eggs; stop when the smoothed best energy stalls
(s = 100, epsilon = 1e-4). This is the supplemental's Algorithm 1; its pipelined Algorithm 2
(render iteration k while scoring k-1) is not shipped.

Two slips in the paper's text, handled here (docs/FIT.md):

* Algorithm 1 compares the new egg with Score(x_j'); Score(x_j), the egg already in nest j,
  is meant (x_j' does not exist).
* The test (E'(k) - E'(k-1)) / E'(k) < epsilon is never positive for a best-so-far energy, so
  as printed it stops at the first iteration where it is defined (k = s + 1). The absolute
  value, |E'(k) - E'(k-1)| / E'(k) < epsilon, matches the paper's 269 iterations on average;
  it is the default (``termination="abs"``; ``"as-printed"`` and ``"none"`` are selectable).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .evaluator import BudgetExhausted, Evaluator

__all__ = ["CuckooSearch", "mantegna_sigma", "levy_steps", "smoothed_energy", "should_terminate"]


def mantegna_sigma(beta: float) -> float:
    """sigma_u of Mantegna's algorithm for Lévy-stable steps of index beta."""
    num = math.gamma(1 + beta) * math.sin(math.pi * beta / 2)
    den = math.gamma((1 + beta) / 2) * beta * 2 ** ((beta - 1) / 2)
    return (num / den) ** (1 / beta)


def levy_steps(rng: np.random.Generator, shape: tuple[int, ...], beta: float = 1.5) -> np.ndarray:
    """Mantegna's method: u / |v|^(1/beta), u ~ N(0, sigma_u^2), v ~ N(0, 1)."""
    u = rng.standard_normal(shape) * mantegna_sigma(beta)
    v = rng.standard_normal(shape)
    return u / np.abs(v) ** (1 / beta)


def smoothed_energy(e: np.ndarray | list[float], k: int, s: int) -> float:
    """E'(k) = sum_{i=k-s+1}^{k} (i - (k - s)) E(i), iterations counted from 1 (paper eq. 5)."""
    e = np.asarray(e, dtype=np.float64)
    if k < s:
        raise ValueError(f"E'({k}) needs {s} iterations")
    w = np.arange(1, s + 1, dtype=np.float64)
    return float((w * e[k - s : k]).sum())


def should_terminate(e: list[float], s: int = 100, eps: float = 1e-4, mode: str = "abs") -> bool:
    """The paper's stopping test after iteration k = len(e); defined from k = s + 1."""
    if mode == "none":
        return False
    k = len(e)
    if k < s + 1:
        return False
    cur, prev = smoothed_energy(e, k, s), smoothed_energy(e, k - 1, s)
    if cur == 0:
        return True
    d = (cur - prev) / cur
    if mode == "as-printed":
        return d < eps
    if mode == "abs":
        return abs(d) < eps
    raise ValueError(f"termination must be abs, as-printed or none, got {mode!r}")


@dataclass
class CuckooSearch:
    """Cuckoo search on [0, 1]^d. ``run(evaluator, rng)`` returns the best point.

    Details the paper leaves open, taken from Yang & Deb's reference code: the Lévy step is
    ``alpha * L * (x_i - x_best) * N(0, 1)`` with alpha = 0.01; the mutation egg is
    ``x_i + r * (x_p - x_q) * [U > pa]`` (r ~ U(0, 1) once per iteration, p and q random
    permutations, pa = 0.25); eggs are clipped into the box. Within one phase all eggs are drawn
    first and scored as one batch (the paper renders batches), then nests are updated in order.
    """

    n_nests: int = 25
    n_abandon: int = 5
    beta: float = 1.5
    alpha: float = 0.01
    pa: float = 0.25
    smoothing: int = 100
    eps: float = 1e-4
    termination: str = "abs"
    x0: np.ndarray | None = None  #: optional initial egg(s), (m, d), placed in the first nests

    name = "cuckoo"

    # --- egg generation -------------------------------------------------------------------
    def _levy_eggs(self, rng, nests, best):
        n, d = nests.shape
        step = levy_steps(rng, (n, d), self.beta)
        eggs = nests + self.alpha * step * (nests - best) * rng.standard_normal((n, d))
        targets = rng.integers(0, n, size=n)
        return np.clip(eggs, 0.0, 1.0), targets

    def _mutation_eggs(self, rng, nests):
        n, d = nests.shape
        keep = rng.random((n, d)) > self.pa
        r = rng.random()
        step = r * (nests[rng.permutation(n)] - nests[rng.permutation(n)])
        return np.clip(nests + step * keep, 0.0, 1.0)

    def _random_eggs(self, rng, d):
        return rng.random((self.n_abandon, d))

    def _init(self, ev: Evaluator, rng):
        d = ev.dim
        nests = rng.random((self.n_nests, d))
        if self.x0 is not None:
            x0 = np.atleast_2d(np.asarray(self.x0, dtype=np.float64))[: self.n_nests]
            nests[: len(x0)] = np.clip(x0, 0, 1)
        fit = ev.evaluate(nests)
        ev.end_iteration(algorithm="cuckoo-init")  # a log line (and a saved best) before the first iteration
        return nests, fit

    # --- updates ----------------------------------------------------------------------------
    @staticmethod
    def _lay(nests, fit, eggs, f_eggs, targets):
        for i, j in enumerate(targets):
            if f_eggs[i] < fit[j]:  # Score(x_j), not the printed Score(x_j')
                nests[j], fit[j] = eggs[i], f_eggs[i]

    @staticmethod
    def _mutate(nests, fit, eggs, f_eggs):
        better = f_eggs < fit
        nests[better], fit[better] = eggs[better], f_eggs[better]

    @staticmethod
    def _abandon(nests, fit, eggs, f_eggs):
        worst = np.argsort(fit, kind="stable")[-len(eggs) :]
        nests[worst], fit[worst] = eggs, f_eggs

    # --- the algorithm ---------------------------------------------------------------------
    def run(self, ev: Evaluator, rng: np.random.Generator) -> np.ndarray:
        try:
            self._run(ev, rng)
        except BudgetExhausted:
            pass
        return ev.best_x

    def _run(self, ev: Evaluator, rng) -> None:
        nests, fit = self._init(ev, rng)
        energies: list[float] = []
        while True:
            eggs, targets = self._levy_eggs(rng, nests, nests[np.argmin(fit)])
            self._lay(nests, fit, eggs, ev.evaluate(eggs), targets)
            eggs = self._mutation_eggs(rng, nests)
            self._mutate(nests, fit, eggs, ev.evaluate(eggs))
            eggs = self._random_eggs(rng, ev.dim)
            self._abandon(nests, fit, eggs, ev.evaluate(eggs))
            energies.append(float(fit.min()))
            ev.end_iteration(algorithm="cuckoo")
            if should_terminate(energies, self.smoothing, self.eps, self.termination):
                ev.terminated = True
                return
