"""The batch tests' shared photos and the one local batch several tests read."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from .helpers import corrupt, grey, lake, small_settings


@pytest.fixture(scope="session")
def three_photos(tmp_path_factory) -> Path:
    """A folder: lake.jpg, broken.jpg (corrupt), grey.png (no water)."""
    d = tmp_path_factory.mktemp("photos")
    lake(d / "lake.jpg")
    corrupt(d / "broken.jpg")
    grey(d / "grey.png")
    return d


@pytest.fixture(scope="session")
def local_batch(three_photos, tmp_path_factory):
    """The three photos batched once on one local worker (the tests read what it wrote)."""
    import stillwave
    from stillwave.batch import BatchSettings

    out = tmp_path_factory.mktemp("batch") / "out"
    t = time.perf_counter()
    res = stillwave.batch([three_photos], out, BatchSettings(workers=1, threads=1), small_settings())
    return res, time.perf_counter() - t


