"""The water mask's rules, in one place.

A mask is an (H, W) uint8 image, 255 = water, 0 = land; values between are the water layer's
opacity over the photo (a soft edge). A pixel *is water* when its value is at least
``WATER_THRESHOLD``; a photo *has water* when at least ``MIN_WATER_FRACTION`` of its pixels are.
"""

from __future__ import annotations

import numpy as np

from .errors import NoWaterError

__all__ = ["WATER_THRESHOLD", "MIN_WATER_FRACTION", "is_water", "water_fraction", "check_water"]

#: A mask value at or above this is water (half of 255, rounded up).
WATER_THRESHOLD = 128
#: Less water than this (a fraction of the photo's pixels) is refused: there is nothing to animate.
MIN_WATER_FRACTION = 0.005


def is_water(mask: np.ndarray) -> np.ndarray:
    """Boolean image: where the mask counts as water."""
    return np.asarray(mask) >= WATER_THRESHOLD


def water_fraction(mask: np.ndarray) -> float:
    """Fraction of the pixels that are water."""
    return float(is_water(mask).mean())


def check_water(mask: np.ndarray, *, min_fraction: float = MIN_WATER_FRACTION, what: str = "the photo",
                hint: str | None = None) -> float:
    """The water fraction, or NoWaterError (what was found and what to do) when there is too little.

    ``what`` names the mask's origin in the message ("the photo", "your mask"); ``hint`` replaces
    the default advice (pass your own mask with --mask FILE).
    """
    wet = is_water(mask)
    frac = float(wet.mean())
    if frac < min_fraction:
        if hint is None:
            hint = ("if the photo does show water, paint a mask (white = water, same size as the photo) "
                    "and pass it with --mask FILE")
        raise NoWaterError(
            f"{what} has almost no water: {frac * 100:.2f}% of the photo ({int(wet.sum())} pixels; "
            f"at least {min_fraction * 100:.1f}% is needed)" + (f"; {hint}" if hint else ""))
    return frac
