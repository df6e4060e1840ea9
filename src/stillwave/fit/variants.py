"""The energy variants' definitions and the detail weight: what the `fit` and `energy` commands
offer as choices, kept free of torch and numba so that building the CLI stays fast
(`stillwave.fit.energy` re-exports them)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import InputError

__all__ = ["DETAIL_WEIGHT", "FINE_SHARE", "EnergyVariant", "VARIANTS", "check_grid", "energy_variant"]

#: mu: weight of the detail term (see detail_term; 0 switches it off). Chosen on fixed candidates
#: of the authors' demo scenes against the realism judge (docs/FIT.md).
DETAIL_WEIGHT = 0.3
#: The share of the detail term the fit measures where the water is shown (fit.finedetail: windows of
#: the water at the photo's resolution, the video's FFT grid) instead of on the search's crop; 0 gives
#: the crop's term alone. Chosen on the authors' demo scenes with two seeds and three photos
#: (docs/FIT.md).
FINE_SHARE = 1.0

@dataclass(frozen=True)
class EnergyVariant:
    name: str
    size: int  #: render (and histogram) resolution, square
    grid: int  #: FFT grid of the renderer
    stages: int = 5  #: VGG stages used by DISTS
    dists_size: int | None = None  #: DISTS input resolution (None: ``size``)
    march_steps: int = 32
    #: DISTS arithmetic (dists.PRECISIONS). ``full`` is always float32: it is the reported energy.
    #: Left out of the repr, which bench/fit.py uses as the key of the full energy's definition.
    precision: str = field(default="fp32", repr=False)


#: All variants but ``full256`` share the FFT grid (128), hence the wave realisation: with another
#: grid the same seed gives other waves, and a search tuned to one realisation does not transfer
#: (docs/FIT.md, performance).
VARIANTS: dict[str, EnergyVariant] = {
    "full": EnergyVariant("full", 256, 128, 5, None),
    "cheap": EnergyVariant("cheap", 128, 128, 5, 64, precision="auto"),
    "tiny": EnergyVariant("tiny", 64, 128, 5, 64, march_steps=16, precision="auto"),
    "full256": EnergyVariant("full256", 256, 256, 5, None),
    "full-bf16": EnergyVariant("full-bf16", 256, 128, 5, None, precision="auto"),
}


def check_grid(grid, option: str = "--grid") -> None:
    """InputError unless ``grid`` is an FFT grid the renderer takes: an integer power of two
    from 8 to 2048."""
    import operator

    try:
        g = None if isinstance(grid, bool) else operator.index(grid)
    except TypeError:
        g = None
    if g is None or g < 8 or g > 2048 or g & (g - 1):
        raise InputError(f"{option} {grid!r}: the FFT grid must be a power of two from 8 to 2048 (e.g. 128, 256, 512)")


def energy_variant(variant: "str | EnergyVariant", grid: int | None = None) -> EnergyVariant:
    """The named variant, with its FFT grid replaced by ``grid`` when given (named ``NAME@gGRID``).

    The search's 128 grid is not the video's 512 (RenderSettings().grid): with a 1-2 km patch a
    128 grid has 8-16 m cells, and a search can pick parameters that suit that coarse sea only."""
    import dataclasses

    v = VARIANTS[variant] if isinstance(variant, str) else variant
    if grid is not None:
        check_grid(grid)
    if grid is None or int(grid) == v.grid:
        return v
    return dataclasses.replace(v, name=f"{v.name}@g{int(grid)}", grid=int(grid))
