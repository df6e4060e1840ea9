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

    # one line per run of records on the same energy (the refinement logs "energy": its variant;
    # its best energy restarts on that energy's scale)
    segments: list[tuple[str, list[dict]]] = []
    for h in history:
        v = h.get("energy", "search")
        if not segments or segments[-1][0] != v:
            segments.append((v, []))
        segments[-1][1].append(h)
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4), dpi=100)
    colours: dict[str, str] = {}
    for v, seg in segments:
        first = v not in colours
        colours.setdefault(v, f"C{len(colours)}")
        label = ("search energy" if v == "search" else f"refinement ({v})") if first else None
        ax[0].plot([h["evals"] for h in seg], [h["best_energy"] for h in seg], color=colours[v], label=label)
        ax[1].plot([h["seconds"] for h in seg], [h["best_energy"] for h in seg], color=colours[v], label=label)
    ax[0].set_xlabel("evaluations")
    ax[1].set_xlabel("seconds")
    for a in ax:
        a.set_ylabel("best energy")
        a.grid(alpha=0.3)
    if len(colours) > 1:
        ax[0].legend(fontsize=8)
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
