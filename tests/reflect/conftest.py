"""Shared helpers for the reflection tests: a stand-in renderer, so the dataset, training and
stitching code can be tested without (and faster than) the offline renderer."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
if str(REPO / "src") not in sys.path:  # run from a checkout without installing
    sys.path.insert(0, str(REPO / "src"))

SHARED_PHOTOS = REPO.parent / "shared" / "photos"


def standin_render(frame, seed: int) -> np.ndarray:
    """A crude water patch: the texture patch blurred with the wind, tinted by the water colour."""
    from stillwave_train.reflect.dataset import texture_patch

    t = texture_patch(frame).astype(np.float32) / 255.0
    sigma = 0.2 * frame.params.windspeed
    if sigma > 0.3:
        t = cv2.GaussianBlur(t, (0, 0), sigma)
    f = 0.1
    c = (0.8 * t + 0.2 * 0.5) * (f + (1 - f) * (0.5 + 0.5 * frame.params.water_color))
    return np.clip(np.round(c * 255), 0, 255).astype(np.uint8)


@pytest.fixture
def skies_only():
    """Sources when no photo or wallpaper is installed: procedural skies only."""
    from stillwave_train.reflect.dataset import collect_sources

    return collect_sources(shared_photos=Path("/nonexistent"), wallpaper_dirs=(), n_skies=12)
