"""Synthetic test scenes: a sky, a shore with trees and a building, and water below the shoreline
(stillwave.viewer.testing, shared with bench/viewer.py)."""

from __future__ import annotations

from stillwave.viewer.testing import TEST_PARAMS, synthetic_scene

__all__ = ["TEST_PARAMS", "synthetic_scene"]
