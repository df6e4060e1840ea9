"""Fixtures for the segmentation tests. ../shared is the development data (never copied)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
if str(REPO / "src") not in sys.path:
    sys.path.insert(0, str(REPO / "src"))

SHARED = REPO / ".." / "shared"
TFLITE = SHARED / "models" / "deeplabv3_mnv2_ade20k_uint8.tflite"
PHOTOS = SHARED / "photos"


@pytest.fixture
def tflite_path() -> Path:
    if not TFLITE.is_file():
        pytest.skip(f"the ADE20K TFLite model is not here ({TFLITE}); it lives in the development share only")
    return TFLITE


@pytest.fixture
def photo_paths() -> list[Path]:
    if not PHOTOS.is_dir():
        pytest.skip(f"development photos are not here ({PHOTOS})")
    return sorted(p for p in PHOTOS.iterdir() if p.suffix.lower() in (".jpg", ".png"))
