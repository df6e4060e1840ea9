"""The fit: search the render parameters of a scene within a time budget (paper §4, beyond).

``estimate_params(images, config)`` runs the chosen search on the cheap energy over the 7
geometry numbers (the 15 colour numbers solved by least squares for every candidate), or over
all 22 as the paper does (``colors="search"``). Multi-start: a seeded Sobol screening picks
starting points that differ in wind speed and camera height (the paper's ambiguity), each gets a
run of the search. Then (except for the paper's cuckoo search) a refinement: the last
``refine_share`` of the time continues with JADE on ``full-bf16``, the full energy with bf16
convolutions, seeded with the best distinct cheap candidates. The final decision rescores the
best distinct candidates with the full energy (float32), which is what the result reports.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..params import COLOR_NAMES, GEOMETRY_NAMES, PARAM_NAMES, Params
from .energy import DEFAULT_RIDGE, Energy, energy_variant
from .evaluator import BudgetExhausted, Evaluator, IterationLog
from .optimizers import DEFAULT_OPTIMIZER, make_optimizer
from .priors import (HORIZON_CAP_MARGIN, HORIZON_WEIGHT, CameraPrior, clip_to_ranges, horizon_penalty, max_pitch,
                     open_water_top, water_top)
from .settings import FitSettings

__all__ = ["FitResult", "GeometryProblem", "estimate_params", "DEFAULT_OPTIMIZER", "pick_starts",
           "make_energy"]

_GEOM_IDX = np.array([PARAM_NAMES.index(n) for n in GEOMETRY_NAMES])
#: Indices, within the geometry vector, of wind speed and camera height (the ambiguous pair).
_AMBIGUOUS = (GEOMETRY_NAMES.index("windspeed"), GEOMETRY_NAMES.index("height"))
#: Range of log10 of the colour solve's ridge weight, the search's extra coordinate.
RIDGE_LOG10 = (-2.0, 0.5)


@dataclass
class FitResult:
    params: Params
    energy: float  #: final energy (final_variant's, or the search's when final_variant is None)
    dists: float
    hist: float
    search_energy: float  #: best energy of the search (its own variant)
    evals: int
    seconds: float
    search_seconds: float
    history: list[IterationLog]
    metric: str
    variant: str
    final_variant: str | None
    terminated: bool
    interrupted: bool = False
    refine_energy: float | None = None  #: best energy of the refinement (refine_variant), if it ran
    refine_evals: int = 0  #: evaluations of the refinement (included in evals)


#: Energy added per unit of the water's share that the candidate's camera cannot show as water.
COVERAGE_PENALTY = 4.0


class GeometryProblem:
    """A :class:`~stillwave.fit.evaluator.Problem` over unit vectors of the geometry (or all 22)."""

    def __init__(self, energy: Energy, base: Params, colors: str = "solve", keep: int = 64, ranges: dict | None = None,
                 horizon_top: float | None = None, horizon_weight: float = HORIZON_WEIGHT,
                 camera: CameraPrior | None = None, horizon_cap: float | None = None):
        from ..params import SPEC_BY_NAME

        self.energy = energy
        # the box searched, per geometry number, in Params unit coordinates (solve mode only)
        self._lo = np.zeros(len(_GEOM_IDX))
        self._hi = np.ones(len(_GEOM_IDX))
        for name, (a, b) in (ranges or {}).items():
            spec, i = SPEC_BY_NAME[name], GEOMETRY_NAMES.index(name)
            self._lo[i] = (max(a, spec.lo) - spec.lo) / (spec.hi - spec.lo)
            self._hi[i] = (min(b, spec.hi) - spec.lo) / (spec.hi - spec.lo)
        self.horizon_top = horizon_top
        self.horizon_weight = horizon_weight
        self.camera = camera
        # the lowest row (normalised) the horizon may take: the pitch's range follows the fov
        self.horizon_cap = horizon_cap
        self.base = base
        self.colors = colors
        # with solved colours, one more coordinate: log10 of the solve's ridge weight, in [-2, 0.5]
        self.dim = len(GEOMETRY_NAMES) + 1 if colors == "solve" else len(PARAM_NAMES)
        self._base_u = base.to_unit()
        self.keep = keep
        self.best: list[tuple[float, np.ndarray, Params]] = []  # sorted (energy + prior, x, params)
        self._raw: dict[int, float] = {}  # id(params) of the kept sets -> the energy without the prior

    def to_params(self, x: np.ndarray) -> Params:
        if self.colors == "search":
            return self._capped(Params.from_unit(x))
        u = self._base_u.copy()
        u[_GEOM_IDX] = self._lo + (self._hi - self._lo) * np.clip(x[: len(_GEOM_IDX)], 0.0, 1.0)
        return self._capped(Params.from_unit(u))

    def _pitch_range(self, fov: float | None = None) -> tuple[float, float]:
        """(lowest, highest) pitch searched (deg): the box's; given the fov, its top lowered so
        that the horizon stays at or above horizon_cap."""
        from ..params import SPEC_BY_NAME

        spec = SPEC_BY_NAME["angle"]
        if self.colors == "search":
            lo, hi = spec.lo, spec.hi
        else:
            i = GEOMETRY_NAMES.index("angle")
            lo, hi = (spec.lo + (spec.hi - spec.lo) * float(b) for b in (self._lo[i], self._hi[i]))
        if self.horizon_cap is not None and fov is not None:
            hi = max(lo, min(hi, max_pitch(fov, self.horizon_cap)))
        return lo, hi

    def _capped(self, p: Params) -> Params:
        """The candidate with its pitch coordinate read in the pitch range its fov allows."""
        if self.horizon_cap is None:
            return p
        from ..params import SPEC_BY_NAME

        spec = SPEC_BY_NAME["angle"]
        lo, hi = self._pitch_range(p.fov)
        blo, bhi = self._pitch_range()
        t = 0.0 if bhi <= blo else (p.angle - blo) / (bhi - blo)
        return p.replace(angle=float(min(spec.hi, max(spec.lo, lo + t * (hi - lo)))))

    @staticmethod
    def ridge(x: np.ndarray) -> float:
        return float(10.0 ** (RIDGE_LOG10[0] + (RIDGE_LOG10[1] - RIDGE_LOG10[0]) * float(np.clip(x[-1], 0, 1))))

    def allowed(self, p: Params) -> Params:
        """``p`` with its pitch brought into the range its fov allows (a start, say)."""
        if self.horizon_cap is None:
            return p
        lo, hi = self._pitch_range(p.fov)
        return p.replace(angle=float(min(max(p.angle, lo), hi)))

    def to_unit(self, p: Params, ridge: float = DEFAULT_RIDGE) -> np.ndarray:
        if self.horizon_cap is not None:  # the inverse of _capped: the pitch's place in its range
            lo, hi = self._pitch_range(p.fov)
            blo, bhi = self._pitch_range()
            t = 0.0 if hi <= lo else min(1.0, max(0.0, (p.angle - lo) / (hi - lo)))
            p = p.replace(angle=blo + t * (bhi - blo))
        u = p.to_unit()
        if self.colors == "search":
            return u
        r = (math.log10(ridge) - RIDGE_LOG10[0]) / (RIDGE_LOG10[1] - RIDGE_LOG10[0])
        g = np.clip((u[_GEOM_IDX] - self._lo) / np.maximum(self._hi - self._lo, 1e-12), 0.0, 1.0)
        return np.concatenate([g, [r]])

    def prior(self, p: Params) -> float:
        """The penalties added to the energy: uncovered water, the camera prior and the horizon prior when on."""
        cam = 0.0 if self.camera is None else self.camera.penalty(p)
        return (COVERAGE_PENALTY * (1.0 - self.energy.coverage(p)) + cam
                + horizon_penalty(p, self.horizon_top, self.horizon_weight))

    def render(self, x: np.ndarray):
        ps = [self.to_params(xi) for xi in x]
        if self.colors == "solve":
            frames, ps = self.energy.render_solved(ps, [self.ridge(xi) for xi in x])
        else:
            frames = self.energy.render(ps)
        return frames, ps, np.array(x), self.energy.fine_grads(ps)

    def score(self, rendered) -> np.ndarray:
        frames, ps, x, fine = rendered
        raw = self.energy.score(frames, fine).energy
        # a camera whose horizon cuts through the water leaves part of it as the untouched
        # photo, which would score as a perfect match there: penalise the uncovered share
        e = raw + np.array([self.prior(p) for p in ps])
        for ei, ri, xi, pi in zip(e, raw, x, ps):
            if len(self.best) < self.keep or ei < self.best[-1][0]:
                self.best.append((float(ei), xi.copy(), pi))
                self._raw[id(pi)] = float(ri)
                self.best.sort(key=lambda t: t[0])
                for gone in self.best[self.keep :]:
                    self._raw.pop(id(gone[2]), None)
                del self.best[self.keep :]
        return e

    def raw_energy(self, cand: tuple[float, np.ndarray, Params]) -> float:
        """The energy of a kept candidate without the penalties (what `stillwave energy` prints)."""
        return self._raw.get(id(cand[2]), cand[0])

    def evaluate(self, x: np.ndarray, chunk: int = 4) -> np.ndarray:
        """score(render(x)), rendering chunk i + 1 in a worker thread while chunk i is scored."""
        if len(x) <= chunk:
            return self.score(self.render(x))
        from concurrent.futures import ThreadPoolExecutor

        parts = [x[i : i + chunk] for i in range(0, len(x), chunk)]
        out = []
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="fit-render") as pool:
            fut = pool.submit(self.render, parts[0])
            for i in range(len(parts)):
                rendered = fut.result()
                if i + 1 < len(parts):
                    fut = pool.submit(self.render, parts[i + 1])
                out.append(self.score(rendered))
        return np.concatenate(out)

    def distinct_best(self, n: int, min_dist: float = 0.05) -> list[tuple[float, np.ndarray, Params]]:
        out: list[tuple[float, np.ndarray, Params]] = []
        for cand in self.best:
            if all(np.max(np.abs(cand[1] - o[1])) >= min_dist for o in out):
                out.append(cand)
            if len(out) >= n:
                break
        return out


class ColorPolishProblem:
    """The 15 colour numbers of one candidate, its geometry (so its rendered components) fixed.

    Shading is cheap once the components are known, so every evaluation costs one DISTS and one
    histogram, not a render: the least-squares colours are refined on the energy itself.
    """

    def __init__(self, energy: Energy, params: Params):
        from ..render import render_components

        e = energy
        s = e.variant.size
        self.energy = energy
        self.params = params
        self.comp = render_components(e.images, params, e.time, size=(s, s), window=e.window, settings=e.settings)
        # the geometry is fixed: the windows' detail is taken as the base colours' (a colour change
        # scales the luminance gradients of the crop and the windows alike; the crop's are rescored)
        fine = e.fine_grads([params])
        self.fine = None if fine is None else fine[0]
        self.idx = np.array([PARAM_NAMES.index(n) for n in COLOR_NAMES])
        self.dim = len(self.idx)
        self.best: tuple[float, Params] = (math.inf, params)

    def to_params(self, x: np.ndarray) -> Params:
        u = self.params.to_unit()
        u[self.idx] = x
        return Params.from_unit(u)

    def to_unit(self) -> np.ndarray:
        return self.params.to_unit()[self.idx]

    def render(self, x: np.ndarray):
        ps = [self.to_params(xi) for xi in x]
        frames = np.stack([np.clip(np.rint(self.comp.shade(p) * 255.0), 0, 255).astype(np.uint8) for p in ps])
        return frames, ps

    def score(self, rendered) -> np.ndarray:
        frames, ps = rendered
        fine = None if self.fine is None else np.repeat(self.fine[None], len(frames), axis=0)
        e = self.energy.score(frames, fine).energy
        i = int(np.argmin(e))
        if e[i] < self.best[0]:
            self.best = (float(e[i]), ps[i])
        return e


def pick_starts(x: np.ndarray, f: np.ndarray, n: int, dims: Sequence[int], min_dist: float = 0.2) -> np.ndarray:
    """Up to n of the best points, pairwise at least ``min_dist`` apart in ``dims`` (unit coords)."""
    chosen: list[int] = []
    for i in np.argsort(f, kind="stable"):
        if not np.isfinite(f[i]):
            break
        if all(np.linalg.norm(x[i, list(dims)] - x[j, list(dims)]) >= min_dist for j in chosen):
            chosen.append(int(i))
        if len(chosen) >= n:
            break
    return x[chosen]


def estimate_params(
    images,
    config: FitSettings = FitSettings(),
    *,
    exif_fov: float | None = None,
    start: Params | None = None,
    extra_starts: Sequence[Params] = (),
    backbone=None,
    on_iteration: Callable[[IterationLog], None] | None = None,
    on_best: Callable[[Params, float], None] | None = None,
    evals_offset: int = 0,
    seconds_offset: float = 0.0,
    energies: tuple[Energy, Energy | None] | tuple[Energy, Energy | None, Energy | None] | None = None,
    t_start: float | None = None,
) -> FitResult:
    """Fit the parameters of the scene in ``images`` (:class:`stillwave.render.SceneImages`).

    ``start``: the initial parameter set (default: the defaults); it is always one start.
    ``extra_starts``: more starting sets (e.g. the best of an interrupted fit, for --resume).
    ``on_best(params, energy)``: called when the search improves (the energy, without the priors' penalties,
    of the current phase:
    the search's variant, then the refinement's, named in the iteration log's ``energy``).
    ``t_start``: ``time.perf_counter()`` when the budget started (default: now), so a caller's
    loading and set-up count against ``budget_seconds``.
    ``energies``: (search, final) or (search, final, refine) energies, made here when not given
    (a missing refine energy too, when the config asks for a refinement).
    A KeyboardInterrupt stops the search; the result is still returned, ``interrupted=True``.
    """
    from .dists import load_backbone

    t0 = time.perf_counter() if t_start is None else t_start
    start = start or Params()
    backbone = backbone or load_backbone()
    if energies is None:
        cheap, final = (make_energy(images, v, config, backbone) if v else None for v in (config.energy, config.final_energy))
        refine = None
    else:
        cheap, final, refine = (*energies, None)[:3]
    if refine is None and _refines(config):
        refine = make_energy(images, config.refine, config, backbone)
    if not _refines(config):
        refine = None
    box = config.box
    if box and config.colors == "solve":  # the start too lies in the searched box
        start = clip_to_ranges(start, box)
        extra_starts = [clip_to_ranges(p, box) for p in extra_starts]
    problem = GeometryProblem(cheap, start, config.colors, ranges=box if config.colors == "solve" else None,
                              **_horizon(images, config, exif_fov))
    start = problem.allowed(start)  # a start whose horizon cuts through the water is lowered
    extra_starts = [problem.allowed(p) for p in extra_starts]
    rng = np.random.default_rng(config.seed)
    import torch

    threads0 = torch.get_num_threads()
    if config.torch_threads:
        torch.set_num_threads(config.torch_threads)
    try:
        return _search(images, config, problem, rng, cheap, final, start, extra_starts, on_iteration, on_best,
                       evals_offset, seconds_offset, t0, refine)
    finally:
        torch.set_num_threads(threads0)


def make_energy(images, variant: str, config: FitSettings, backbone) -> Energy:
    """The energy ``variant`` as the fit uses it: with config's grid and detail weight."""
    return Energy(images, energy_variant(variant, config.grid), backbone=backbone, detail=config.detail_weight,
                  fine_share=config.fine_share)


def _horizon(images, config: FitSettings, exif_fov: float | None = None) -> dict:
    """The priors of the problem: the horizon's (open water) and the camera's."""
    top = open_water_top(images.mask) if config.horizon_prior > 0 else None
    cap = water_top(images.mask) if config.horizon_cap else None
    return {"horizon_top": top, "horizon_weight": config.horizon_prior, "camera": camera_prior(images, config, exif_fov),
            "horizon_cap": None if cap is None else cap + HORIZON_CAP_MARGIN}


def camera_prior(images, config: FitSettings, exif_fov: float | None = None) -> CameraPrior | None:
    """The config's camera prior for the photo of ``images`` (None when its weight is 0)."""
    if config.camera_prior <= 0:
        return None
    h, w = images.mask.shape[:2]
    return CameraPrior.for_photo(w, h, exif_fov, weight=config.camera_prior)


def final_view_energies(images, config: FitSettings, final: Energy | None, backbone) -> list[Energy]:
    """The energies the final decision averages: ``final`` itself (when the views use the fit's
    grid) and the other views, the loop's times k T / n at the search's wave seed."""
    from ..render import RenderSettings
    from .energy import SEARCH_SEED

    if final is None:
        return []
    n, grid = config.final_views, config.final_grid
    if n == 1 and grid is None:
        return [final]
    period = RenderSettings().loop_seconds
    v = energy_variant(config.final_energy or "full", grid if grid is not None else config.grid)
    out = [] if grid is not None else [final]
    for k in range(0 if grid is not None else 1, n):
        out.append(Energy(images, v, backbone=backbone, detail=config.detail_weight, seed=SEARCH_SEED,
                          time=k * period / n, fine_share=config.fine_share))
    return out


def _refines(config: FitSettings) -> bool:
    return bool(config.refine) and config.refine_share > 0 and not config.optimizer.startswith("cuckoo")


def _search(images, config, problem, rng, cheap, final, start, extra_starts, on_iteration, on_best,
            evals_offset, seconds_offset, t0, refine=None) -> FitResult:

    # time for the final decision: rescore the top candidates with the full energy
    reserve = 0.0
    start_final = None
    views = final_view_energies(images, config, final, final.backbone) if final is not None else []
    if final is not None:
        ts = time.perf_counter()
        start_final = final([start], solve=False)
        t_one = time.perf_counter() - ts
        start_views = _view_energy(views, final, start, start_final)
        t_full = time.perf_counter() - ts
        # the final decision rescores as many candidates as time allows, at least one
        reserve = max(3 * t_full, config.rescore_share * (config.budget_seconds or 0.0))
    search_seconds = None
    if config.budget_seconds is not None:
        # no floor: a set-up that used the budget leaves no search (the fit still ends in time); but
        # when little time is left the final rescoring may keep at most a quarter of it, so a short
        # budget on a slow machine still searches instead of spending all it has left on the reserve
        remaining = max(0.0, config.budget_seconds - (time.perf_counter() - t0))
        reserve = min(reserve, 0.25 * remaining)
        search_seconds = remaining - reserve
    refine_seconds = 0.0
    if refine is not None and search_seconds is not None:
        refine_seconds = config.refine_share * search_seconds
        search_seconds -= refine_seconds
    max_evals, refine_evals = config.max_evals, None
    if refine is not None and config.max_evals is not None:
        refine_evals = config.refine_evals if config.refine_evals is not None else int(round(config.refine_share * config.max_evals))
        max_evals = max(1, config.max_evals - (refine_evals if config.refine_evals is None else 0))
    polish_seconds = 0.0
    if config.colors == "solve" and config.polish > 0 and search_seconds is not None:
        polish_seconds = config.polish * search_seconds
        search_seconds -= polish_seconds
    # (the Evaluator's clock continues a resumed fit's seconds; its budget is this run's)

    setup = time.perf_counter() - t0
    ev = Evaluator(
        problem,
        max_evals=max_evals,
        max_seconds=None if search_seconds is None else seconds_offset + setup + search_seconds,
        evals_offset=evals_offset,
        seconds_offset=seconds_offset + setup,
    )
    last_reported = [math.inf]
    current = [problem]  # the problem whose best is reported (the refinement's, once it runs)

    def iteration(log: IterationLog) -> None:
        if on_iteration:  # first, so that a caller knows the phase (log.extra["energy"]) in on_best
            on_iteration(log)
        best = current[0].best
        if best and best[0][0] < last_reported[0] and on_best:
            last_reported[0] = best[0][0]
            on_best(best[0][2], current[0].raw_energy(best[0]))

    ev.on_iteration = iteration
    x_start = np.atleast_2d([problem.to_unit(p) for p in [start, *extra_starts]])
    interrupted = False
    try:
        starts = x_start
        if config.optimizer.startswith("cuckoo"):
            pass  # the paper's search: random nests plus the given start(s), no screening
        elif config.screen > 0:
            from scipy.stats import qmc

            pts = qmc.Sobol(problem.dim, scramble=True, seed=int(rng.integers(2**31 - 1))).random(config.screen)
            pts = np.concatenate([x_start, pts])
            f = np.full(len(pts), np.inf)
            try:
                for i in range(0, len(pts), 8):
                    f[i : i + 8] = ev.evaluate(pts[i : i + 8])
                    ev.end_iteration(algorithm="screen")
            except BudgetExhausted:
                pass
            dims = _AMBIGUOUS if config.colors == "solve" else (PARAM_NAMES.index("windspeed"), PARAM_NAMES.index("height"))
            starts = np.concatenate([x_start[1:], pick_starts(pts, f, config.n_starts, dims)])
        opt = make_optimizer(config.optimizer, starts=starts, **config.optimizer_options)
        opt.run(ev, rng)
    except BudgetExhausted:
        pass
    except KeyboardInterrupt:
        interrupted = True
    polished: list[Params] = []
    if not interrupted and problem.best and (polish_seconds > 0 or (config.polish > 0 and config.colors == "solve"
                                                                    and config.budget_seconds is None)):
        # refine the colours of the best candidate on the energy itself, its geometry fixed
        pp = ColorPolishProblem(cheap, problem.best[0][2])
        pev = Evaluator(pp, max_seconds=None if config.budget_seconds is None else ev.seconds + polish_seconds,
                        max_evals=None if config.budget_seconds is not None else 200,
                        evals_offset=ev.evals, seconds_offset=ev.seconds, on_iteration=on_iteration)
        pp_best0 = problem.best[0][0]
        pev.best_f, pev.iteration = pp_best0, ev.iteration  # the log continues the search's
        try:
            from .optimizers import CMAES

            CMAES(sigma0=0.05, popsize=12, starts=pp.to_unit()[None]).run(pev, rng)
        except KeyboardInterrupt:
            interrupted = True
        ev.evals = pev.evals
        ev.history.extend(pev.history)
        if pp.best[0] < pp_best0:
            polished.append(pp.best[1])
            problem.best.insert(0, (pp.best[0], problem.to_unit(pp.best[1]), pp.best[1]))
            if on_best:
                on_best(pp.best[1], pp.best[0])
    refined = None
    if refine is not None and not interrupted and problem.best:
        refined, interrupted = _refine(config, problem, refine, ev, rng, start, current, last_reported, iteration,
                                       None if search_seconds is None else ev.max_seconds + refine_seconds, refine_evals,
                                       per_eval=t_one if final is not None else None)
    search_time = time.perf_counter() - t0

    best_cheap = problem.best[0] if problem.best else (math.inf, None, start)
    # the final decision ranks the refinement's candidates when it ran (its energy is the full one's)
    ranked = refined if refined is not None and refined.best else problem
    chosen = best_cheap[2]
    e, d, h = best_cheap[0], math.nan, math.nan
    if final is not None and not interrupted:
        # the start's full energy is known; rescore the best distinct candidates while time allows
        chosen = start
        e, d, h = (float(start_final.energy[0]), float(start_final.dists[0]), float(start_final.hist[0]))
        # candidates are compared with the coverage penalty (see GeometryProblem.score); the
        # energy reported is the metric's own
        fprob = GeometryProblem(final, start, config.colors, horizon_top=problem.horizon_top,
                                horizon_weight=problem.horizon_weight, camera=problem.camera,
                                horizon_cap=problem.horizon_cap)
        best_cmp = start_views + fprob.prior(start)
        deadline = None if config.budget_seconds is None else t0 + config.budget_seconds
        try:
            for k, (_, _, cand) in enumerate(ranked.distinct_best(config.rescore_top)):
                if k > 0 and deadline is not None and time.perf_counter() + t_full > deadline:
                    break
                ts = time.perf_counter()
                terms = final([cand], solve=False)
                cmp = _view_energy(views, final, cand, terms) + fprob.prior(cand)
                t_full = time.perf_counter() - ts
                if cmp < best_cmp:
                    best_cmp = cmp
                    chosen, e, d, h = cand, float(terms.energy[0]), float(terms.dists[0]), float(terms.hist[0])
        except KeyboardInterrupt:  # Ctrl-C in the final decision: the search's best is saved as interrupted
            interrupted = True
    elif final is None:
        t = cheap([chosen])
        e, d, h = float(t.energy[0]), float(t.dists[0]), float(t.hist[0])
    return FitResult(
        params=chosen,
        energy=float(e),
        dists=d,
        hist=h,
        search_energy=float(best_cheap[0]),
        evals=ev.evals,
        seconds=seconds_offset + time.perf_counter() - t0,
        search_seconds=search_time,
        history=ev.history,
        metric=(final or cheap).metric_name,
        variant=config.energy,
        final_variant=config.final_energy if not interrupted else None,
        terminated=ev.terminated,
        interrupted=interrupted,
        refine_energy=float(refined.best[0][0]) if refined is not None and refined.best else None,
        refine_evals=0 if refined is None else refined.evals,
    )


def _view_energy(views: list[Energy], final: Energy, p: Params, final_terms) -> float:
    """The mean energy of ``p`` over the final decision's views (``final_terms``: its ``final`` terms)."""
    es = [float(final_terms.energy[0]) if v is final else float(v([p], solve=False).energy[0]) for v in views]
    return float(np.mean(es)) if es else float(final_terms.energy[0])


def _refine(config, problem, refine, ev, rng, start, current, last_reported, iteration, max_seconds, max_evals,
            per_eval=None):
    """The search's last phase: JADE on the refine energy, seeded with the best distinct candidates
    of the cheap search (they are rescored first). Returns (refine problem, interrupted).
    ``per_eval``: seconds one refine evaluation is expected to take (the start's full energy, measured
    at set-up), so that the refinement's first batch (its population) is not begun when it would run
    past the budget: a new Evaluator knows no rate yet (a 60-s fit on a CPU without native bf16 ran
    its 12 seeds for 33 s past its time)."""
    from .optimizers import JADE

    rp = GeometryProblem(refine, start, config.colors, ranges=problem_box(problem), horizon_top=problem.horizon_top,
                         horizon_weight=problem.horizon_weight, camera=problem.camera, horizon_cap=problem.horizon_cap)
    rp.evals = 0
    seeds = np.array([c[1] for c in problem.distinct_best(config.refine_pop, min_dist=0.02)])
    rev = Evaluator(rp, max_evals=max_evals, max_seconds=max_seconds, evals_offset=ev.evals, seconds_offset=ev.seconds)
    rev.iteration = ev.iteration
    if per_eval is not None and max_seconds is not None:
        rev._per_eval = float(per_eval)
    rev.extra = {"energy": refine.variant.name}
    current[0] = rp
    last_reported[0] = math.inf
    rev.on_iteration = iteration
    interrupted = False
    try:
        JADE(popsize=config.refine_pop, starts=seeds).run(rev, rng)
    except BudgetExhausted:
        pass
    except KeyboardInterrupt:
        interrupted = True
    rp.evals = rev.evals - ev.evals
    ev.evals = rev.evals
    ev.iteration = rev.iteration
    ev.history.extend(rev.history)
    return rp, interrupted


def problem_box(problem: GeometryProblem) -> dict:
    """The box of ``problem`` as {name: (lo, hi)} in the parameters' units."""
    from ..params import SPEC_BY_NAME

    out = {}
    for i, name in enumerate(GEOMETRY_NAMES):
        if problem._lo[i] > 0 or problem._hi[i] < 1:
            spec = SPEC_BY_NAME[name]
            out[name] = (spec.lo + problem._lo[i] * (spec.hi - spec.lo), spec.lo + problem._hi[i] * (spec.hi - spec.lo))
    return out
