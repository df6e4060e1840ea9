"""The fit ends within its budget, set-up included (no minimum search time beyond it)."""

import math
import time


def test_setup_that_used_the_budget_leaves_no_search(synth, backbone):
    from stillwave.fit.energy import Energy
    from stillwave.fit.search import estimate_params
    from stillwave.fit.settings import FitSettings

    cheap = Energy(synth[0], "tiny", backbone=backbone)
    full = Energy(synth[0], "full", backbone=backbone)
    cfg = FitSettings(budget_seconds=5.0, seed=0, refine=None)
    # as if loading and set-up had taken 10 s of the 5-s budget: the search must not start
    r = estimate_params(synth[0], cfg, backbone=backbone, energies=(cheap, full), t_start=time.perf_counter() - 10.0)
    assert r.evals == 0
    assert math.isfinite(r.energy)  # the start's full energy is reported (finite)
