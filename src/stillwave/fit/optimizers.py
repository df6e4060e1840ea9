"""The searches beyond the paper, and the registry every caller picks a search from.

* ``cmaes``: CMA-ES (Hansen) from PyPI ``cmaes`` with IPOP restarts (population doubles at
  each restart); restarts begin at the given starting points first (multi-start), then at
  random points, so both sides of the wind/height ambiguity (paper §4) get their own run.
* ``de``: JADE (Zhang & Sanderson 2009), differential evolution current-to-pbest/1/bin with
  adaptive F and CR and an archive.
* ``random``: uniform random search, the floor any search must beat.
* ``cuckoo`` / ``cuckoo-pipelined``: the paper's search (cuckoo.py).

All work on [0, 1]^d through an :class:`~stillwave.fit.evaluator.Evaluator` and are seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .cuckoo import CuckooSearch
from .evaluator import BudgetExhausted, Evaluator

__all__ = ["CMAES", "JADE", "RandomSearch", "OPTIMIZERS", "make_optimizer"]


@dataclass
class CMAES:
    """IPOP-CMA-ES in the unit box. ``starts``: (m, d) initial means, tried in order."""

    sigma0: float = 0.25
    popsize: int | None = None  #: first population; default 4 + 3 ln d
    ipop_factor: float = 2.0
    max_popsize: int = 256
    starts: np.ndarray | None = None
    tolx: float = 1e-4

    name = "cmaes"

    def run(self, ev: Evaluator, rng: np.random.Generator) -> np.ndarray:
        from cmaes import CMA

        d = ev.dim
        pop = self.popsize or 4 + int(3 * math.log(d))
        starts = [] if self.starts is None else list(np.atleast_2d(self.starts))
        restart = 0
        try:
            while True:
                mean = np.clip(starts[restart], 0.05, 0.95) if restart < len(starts) else rng.uniform(0.1, 0.9, d)
                # more restarts at the first population while starting points remain (multi-start),
                # then IPOP growth
                opt = CMA(
                    mean=mean.astype(np.float64),
                    sigma=self.sigma0,
                    bounds=np.tile([0.0, 1.0], (d, 1)),
                    seed=int(rng.integers(2**31 - 1)),
                    population_size=pop,
                )
                while True:
                    xs = np.array([opt.ask() for _ in range(opt.population_size)])
                    fs = ev.evaluate(xs)
                    opt.tell(list(zip(xs, np.where(np.isfinite(fs), fs, 1e9))))
                    ev.end_iteration(algorithm="cmaes", restart=restart, popsize=pop, sigma=float(opt._sigma))
                    if opt.should_stop() or float(opt._sigma) * float(np.sqrt(np.max(np.diag(opt._C)))) < self.tolx:
                        break
                restart += 1
                if restart >= len(starts):
                    pop = min(int(pop * self.ipop_factor), self.max_popsize)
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


@dataclass
class RandomSearch:
    batch: int = 16
    starts: np.ndarray | None = None

    name = "random"

    def run(self, ev: Evaluator, rng: np.random.Generator) -> np.ndarray:
        try:
            if self.starts is not None:
                ev.evaluate(np.atleast_2d(self.starts))
            while True:
                ev.evaluate(rng.random((self.batch, ev.dim)))
                ev.end_iteration(algorithm="random")
        except BudgetExhausted:
            pass
        return ev.best_x


def _cuckoo(starts=None, **kw):
    return CuckooSearch(x0=starts, **kw)


def _cuckoo_pipelined(starts=None, **kw):
    return CuckooSearch(x0=starts, pipelined=True, **kw)


#: name -> factory(starts=None, **options)
OPTIMIZERS: dict[str, Callable[..., object]] = {
    "cmaes": lambda starts=None, **kw: CMAES(starts=starts, **kw),
    "de": lambda starts=None, **kw: JADE(starts=starts, **kw),
    "cuckoo": _cuckoo,
    "cuckoo-pipelined": _cuckoo_pipelined,
    "random": lambda starts=None, **kw: RandomSearch(starts=starts, **kw),
}


def make_optimizer(name: str, **kw):
    try:
        return OPTIMIZERS[name](**kw)
    except KeyError:
        raise ValueError(f"unknown optimizer {name!r}; choose from {', '.join(OPTIMIZERS)}") from None
