"""Pictures of a fit: energy against evaluations and seconds (fit.png), photo beside render (best.png)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..io import atomic_path, save_png

__all__ = ["save_fit_png", "save_best_png"]


def save_fit_png(path: Path, history: Sequence[dict], *, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ev = [h["evals"] for h in history]
    e = [h["best_energy"] for h in history]
    s = [h["seconds"] for h in history]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4), dpi=100)
    ax[0].plot(ev, e)
    ax[0].set_xlabel("evaluations")
    ax[1].plot(s, e)
    ax[1].set_xlabel("seconds")
    for a in ax:
        a.set_ylabel("best energy")
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def save_best_png(path: Path, energy, params) -> None:
    """The photo's water crop and the render of ``params``, side by side, at the energy's size."""
    frame = energy.render([params])[0]
    save_png(path, np.concatenate([energy.target, frame], axis=1))
