"""The searches beyond the paper, and the registry every caller picks a search from.

* ``cmaes``: CMA-ES (Hansen) from PyPI ``cmaes`` with IPOP restarts (population doubles at
  each restart); restarts begin at the given starting points first (multi-start), then at
  random points, so both sides of the wind/height ambiguity (paper §4) get their own run.
* ``de``: JADE (Zhang & Sanderson 2009), differential evolution current-to-pbest/1/bin with
  adaptive F and CR and an archive; the default (search.DEFAULT_OPTIMIZER), by measurement.
* ``cuckoo``: the paper's search (cuckoo.py).

All work on [0, 1]^d through an :class:`~stillwave.fit.evaluator.Evaluator` and are seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .cuckoo import CuckooSearch
from .evaluator import BudgetExhausted, Evaluator

__all__ = ["CMAES", "JADE", "OPTIMIZERS", "make_optimizer"]


@dataclass
class CMAES:
    """IPOP-CMA-ES in the unit box, with multi-start.

    ``starts`` (m, d): initial means. Each start first gets a short run (``share`` of the budget);
    then the run with the best point continues; when it converges, IPOP restarts follow (population
    doubled, random mean), so both sides of an ambiguity are explored before the budget is spent
    on one of them.
    """

    sigma0: float = 0.25
    popsize: int | None = None  #: first population; default 4 + 3 ln d
    ipop_factor: float = 2.0
    max_popsize: int = 256
    starts: np.ndarray | None = None
    share: float = 0.15  #: budget fraction of each start's first run (with several starts)
    tolx: float = 1e-4

    name = "cmaes"

    def _new(self, mean, pop, rng, d):
        from cmaes import CMA

        return CMA(mean=np.clip(mean, 0.02, 0.98).astype(np.float64), sigma=self.sigma0,
                   bounds=np.tile([0.0, 1.0], (d, 1)), seed=int(rng.integers(2**31 - 1)), population_size=pop)

    def _converged(self, opt) -> bool:
        return opt.should_stop() or float(opt._sigma) * float(np.sqrt(np.max(np.diag(opt._C)))) < self.tolx

    def _generation(self, ev, opt, tag) -> float:
        xs = np.array([opt.ask() for _ in range(opt.population_size)])
        fs = ev.evaluate(xs)
        opt.tell(list(zip(xs, np.where(np.isfinite(fs), fs, 1e9))))
        ev.end_iteration(algorithm="cmaes", run=tag, popsize=opt.population_size, sigma=round(float(opt._sigma), 5))
        return float(np.min(fs))

    def run(self, ev: Evaluator, rng: np.random.Generator) -> np.ndarray:
        d = ev.dim
        pop0 = self.popsize or 4 + int(3 * math.log(d))
        starts = [] if self.starts is None else list(np.atleast_2d(self.starts))
        try:
            runs = []  # (best f, optimizer, tag)
            if len(starts) > 1 and (ev.max_evals or ev.max_seconds):
                for k, mean in enumerate(starts):
                    opt, best = self._new(mean, pop0, rng, d), math.inf
                    stop_at = ev.fraction_used() + self.share
                    while ev.fraction_used() < stop_at and not self._converged(opt):
                        best = min(best, self._generation(ev, opt, f"start{k}"))
                    runs.append((best, k, opt))
                # continue the most promising start
                _, k, opt = min(runs, key=lambda r: (r[0], r[1]))
                tag = f"start{k}"
            else:
                opt, tag = self._new(starts[0] if starts else rng.uniform(0.1, 0.9, d), pop0, rng, d), "start0"
            pop, restart = pop0, 0
            while True:
                while not self._converged(opt):
                    self._generation(ev, opt, tag)
                restart += 1
                pop = min(int(pop * self.ipop_factor), self.max_popsize)
                opt, tag = self._new(rng.uniform(0.1, 0.9, d), pop, rng, d), f"ipop{restart}"
        except BudgetExhausted:
            pass
        return ev.best_x


@dataclass
class JADE:
    """JADE: DE/current-to-pbest/1/bin with adaptive F, CR and an external archive."""

    popsize: int = 20
    p: float = 0.2
    c: float = 0.1
    starts: np.ndarray | None = None

    name = "de"

    def run(self, ev: Evaluator, rng: np.random.Generator) -> np.ndarray:
        d = ev.dim
        n = self.popsize
        pop = rng.random((n, d))
        if self.starts is not None:
            s = np.atleast_2d(self.starts)[:n]
            pop[: len(s)] = s
        try:
            fit = ev.evaluate(pop)
            ev.end_iteration(algorithm="de")
            mu_cr, mu_f = 0.5, 0.5
            archive = np.empty((0, d))
            while True:
                cr = np.clip(rng.normal(mu_cr, 0.1, n), 0, 1)
                f = mu_f + 0.1 * rng.standard_cauchy(n)
                while np.any(f <= 0):
                    bad = f <= 0
                    f[bad] = mu_f + 0.1 * rng.standard_cauchy(bad.sum())
                f = np.minimum(f, 1.0)
                order = np.argsort(fit)
                npb = max(1, int(round(self.p * n)))
                pbest = pop[order[rng.integers(0, npb, n)]]
                r1 = np.array([rng.choice([j for j in range(n) if j != i]) for i in range(n)])
                union = np.concatenate([pop, archive])
                r2 = rng.integers(0, len(union), n)
                v = pop + f[:, None] * (pbest - pop) + f[:, None] * (pop[r1] - union[r2])
                # out of the box: halfway back towards the parent (JADE's rule)
                v = np.where(v < 0, pop / 2, v)
                v = np.where(v > 1, (pop + 1) / 2, v)
                mask = rng.random((n, d)) < cr[:, None]
                mask[np.arange(n), rng.integers(0, d, n)] = True
                u = np.where(mask, v, pop)
                fu = ev.evaluate(u)
                win = fu < fit
                if win.any():
                    archive = np.concatenate([archive, pop[win]])
                    if len(archive) > n:
                        archive = archive[rng.permutation(len(archive))[:n]]
                    mu_cr = (1 - self.c) * mu_cr + self.c * cr[win].mean()
                    mu_f = (1 - self.c) * mu_f + self.c * (f[win] ** 2).sum() / f[win].sum()
                pop[win], fit[win] = u[win], fu[win]
                ev.end_iteration(algorithm="de", mu_f=round(mu_f, 4), mu_cr=round(mu_cr, 4))
        except BudgetExhausted:
            pass
        return ev.best_x


def _cuckoo(starts=None, **kw):
    return CuckooSearch(x0=starts, **kw)


#: name -> factory(starts=None, **options)
#: The default search (chosen by bench/fit.py); search.py and the CLI read it from here.
DEFAULT_OPTIMIZER = "de"

OPTIMIZERS: dict[str, Callable[..., object]] = {
    "cmaes": lambda starts=None, **kw: CMAES(starts=starts, **kw),
    "de": lambda starts=None, **kw: JADE(starts=starts, **kw),
    "cuckoo": _cuckoo,
}


def make_optimizer(name: str, **kw):
    try:
        return OPTIMIZERS[name](**kw)
    except KeyError:
        raise ValueError(f"unknown optimizer {name!r}; choose from {', '.join(OPTIMIZERS)}") from None
