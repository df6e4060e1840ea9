"""Book-keeping shared by every search: budget, best so far, one log line per iteration.

A search sees a :class:`Problem` (batches of unit vectors in [0, 1]^d -> energies, split into
``render`` and ``score``) through an :class:`Evaluator`, which counts evaluations and seconds and
stops the search at its budget.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

__all__ = ["Problem", "FunctionProblem", "Evaluator", "BudgetExhausted", "IterationLog"]


class Problem(Protocol):
    dim: int

    def render(self, x: np.ndarray) -> Any:
        """(n, dim) float64 in [0, 1] -> whatever ``score`` needs (frames)."""

    def score(self, rendered: Any) -> np.ndarray:
        """-> (n,) float64 energies, lower is better."""


@dataclass
class FunctionProblem:
    """A plain function of a unit vector (tests, benchmarks on standard functions)."""

    fn: Callable[[np.ndarray], float]
    dim: int

    def render(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=np.float64)

    def score(self, rendered: np.ndarray) -> np.ndarray:
        return np.array([float(self.fn(r)) for r in rendered])


class BudgetExhausted(Exception):
    """Raised inside a search when its evaluation or time budget is spent."""


@dataclass
class IterationLog:
    iteration: int
    evals: int
    best: float
    seconds: float
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"iteration": self.iteration, "evals": self.evals, "best_energy": self.best, "seconds": round(self.seconds, 4), **self.extra}


class Evaluator:
    """Counts evaluations and wall seconds, keeps the best point, logs iterations.

    ``max_evals`` / ``max_seconds``: the budget (None = unlimited). A batch is never cut: the
    budget is checked before each batch, so the last one may overshoot by one batch.
    ``on_iteration(log)`` is called at the end of each iteration of the search.
    """

    def __init__(
        self,
        problem: Problem,
        *,
        max_evals: int | None = None,
        max_seconds: float | None = None,
        on_iteration: Callable[[IterationLog], None] | None = None,
        on_improve: Callable[[np.ndarray, float], None] | None = None,
        evals_offset: int = 0,
        seconds_offset: float = 0.0,
    ):
        self.problem = problem
        self.dim = problem.dim
        self.max_evals = max_evals
        self.max_seconds = max_seconds
        self.on_iteration = on_iteration
        self.on_improve = on_improve
        self.evals = evals_offset
        self._evals0 = evals_offset
        self._t0 = time.perf_counter() - seconds_offset
        self._per_eval: float | None = None  #: seconds per evaluation in the latest batch
        self.best_x: np.ndarray | None = None
        self.best_f = float("inf")
        self.iteration = 0
        self.terminated = False  #: the search stopped by its own criterion, not the budget
        self.history: list[IterationLog] = []
        self.extra: dict = {}  #: added to every iteration's log record (e.g. the energy variant of a phase)

    @property
    def seconds(self) -> float:
        return time.perf_counter() - self._t0

    @property
    def exhausted(self) -> bool:
        if self.max_evals is not None and self.evals - self._evals0 >= self.max_evals:
            return True
        return self.max_seconds is not None and self.seconds >= self.max_seconds

    def fraction_used(self) -> float:
        """How much of the budget is spent, in [0, 1] (0 when there is no budget)."""
        f = 0.0
        if self.max_evals:
            f = max(f, (self.evals - self._evals0) / self.max_evals)
        if self.max_seconds:
            f = max(f, self.seconds / self.max_seconds)
        return min(f, 1.0)

    def check(self, n: int = 0) -> None:
        """Raise BudgetExhausted if the budget is spent, or if a batch of ``n`` more evaluations
        would, at the rate seen so far, run past the time budget by more than half a batch."""
        if self.exhausted:
            raise BudgetExhausted
        # the rate of the latest batch, not the mean: the first batch may include JIT compilation
        if n and self.max_seconds is not None and self._per_eval is not None:
            if self.seconds + 0.5 * n * self._per_eval > self.max_seconds:
                raise BudgetExhausted

    # --- evaluation ----------------------------------------------------------------------
    def render(self, x: np.ndarray) -> Any:
        return self.problem.render(np.clip(np.asarray(x, dtype=np.float64).reshape(-1, self.dim), 0.0, 1.0))

    def score(self, rendered: Any, x: np.ndarray) -> np.ndarray:
        return self._record(x, self.problem.score(rendered))

    def _record(self, x: np.ndarray, f: np.ndarray) -> np.ndarray:
        f = np.asarray(f, dtype=np.float64).reshape(-1)
        x = np.clip(np.asarray(x, dtype=np.float64).reshape(-1, self.dim), 0.0, 1.0)
        f = np.where(np.isfinite(f), f, np.inf)
        self.evals += len(f)
        i = int(np.argmin(f)) if len(f) else 0
        if len(f) and f[i] < self.best_f:
            self.best_f = float(f[i])
            self.best_x = x[i].copy()
            if self.on_improve:
                self.on_improve(self.best_x, self.best_f)
        return f

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """(n, dim) -> (n,) energies. Raises BudgetExhausted before a batch if the budget is spent."""
        x = np.clip(np.asarray(x, dtype=np.float64).reshape(-1, self.dim), 0.0, 1.0)
        self.check(len(x))
        t = time.perf_counter()
        if hasattr(self.problem, "evaluate"):  # a problem that overlaps its own rendering and scoring
            f = self._record(x, self.problem.evaluate(x))
        else:
            f = self.score(self.render(x), x)
        if len(x):
            self._per_eval = (time.perf_counter() - t) / len(x)
        return f

    def end_iteration(self, **extra: Any) -> IterationLog:
        self.iteration += 1
        log = IterationLog(self.iteration, self.evals, self.best_f, self.seconds, {**self.extra, **extra})
        self.history.append(log)
        if self.on_iteration:
            self.on_iteration(log)
        return log
