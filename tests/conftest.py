"""Shared test fixtures: paths, a small synthetic scene, and the golden-image flag."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = (REPO / ".." / "shared").resolve()
PHOTOS = SHARED / "photos"


def pytest_addoption(parser):
    parser.addoption("--regen-golden", action="store_true", help="rewrite the golden images instead of comparing")


@pytest.fixture
def regen_golden(request) -> bool:
    return bool(request.config.getoption("--regen-golden") or os.environ.get("STILLWAVE_REGEN_GOLDEN"))


def need_photos() -> Path:
    if not PHOTOS.is_dir():
        pytest.skip(f"development photos not found at {PHOTOS} (../shared is absent)")
    return PHOTOS


def synthetic_scene(w: int = 96, h: int = 64, shore: float = 0.5, seed: int = 0):
    """(photo, mask, reflection): a sky gradient, a dark shore with trees, water below ``shore``."""
    from stillwave.render.textures import mirror_texture

    rng = np.random.default_rng(seed)
    y = np.linspace(0, 1, h)[:, None, None]
    sky = (np.array([70, 110, 200]) * (1 - y) + np.array([230, 200, 210]) * y).astype(np.float64)
    photo = np.broadcast_to(sky, (h, w, 3)).copy()
    sy = int(h * shore)
    # a tree line of random heights standing on the shore
    heights = (rng.random(w) * 0.2 * h).astype(int) + 2
    for x in range(w):
        photo[sy - heights[x] : sy, x] = (30, 50, 35)
    photo[sy:] = (40, 60, 90)
    photo = np.clip(photo, 0, 255).astype(np.uint8)
    mask = np.zeros((h, w), np.uint8)
    mask[sy:] = 255
    return photo, mask, mirror_texture(photo, mask)


@pytest.fixture(scope="session")
def make_synthetic_scene():
    """The :func:`synthetic_scene` factory as a fixture (test modules don't import conftest)."""
    return synthetic_scene


@pytest.fixture(scope="session")
def photos_dir() -> Path:
    return need_photos()


@pytest.fixture(scope="session")
def browser():
    """One headless Debian chromium (installed by .ci/run) driven by Python Playwright with
    executable_path: nothing is downloaded. The viewer's and the studio's browser tests share it."""
    from stillwave.viewer.testing import BROWSER_ARGS, CHROMIUM

    if not Path(CHROMIUM).exists():
        pytest.skip(f"Debian's chromium is not installed at {CHROMIUM} (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("Python playwright is not installed (pip install playwright)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=BROWSER_ARGS)
        yield b
        b.close()

