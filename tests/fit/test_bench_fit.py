"""bench/fit.py's fairness rules: one start that is no scene's truth, references keyed
on what they depend on."""

from __future__ import annotations

import importlib
import shutil
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench_fit():
    # bench is a package run from the repository root (python -m bench.fit)
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    return importlib.import_module("bench.fit")


def test_start_is_no_synthetic_truth(bench_fit):
    from stillwave.params import GEOMETRY_NAMES, Params

    start = bench_fit.start_params()
    for name, truth, _ in bench_fit.SYNTHETIC:
        t = Params().replace(**truth)
        same = [n for n in GEOMETRY_NAMES if abs(getattr(start, n) - getattr(t, n)) < 1e-9]
        assert not same, (name, same)
        assert bench_fit.param_error(start, t)["mean"] > bench_fit.PARAM_ERROR_BOUND  # recovering it is work


def _images(seed):
    rng = np.random.default_rng(seed)
    return SimpleNamespace(photo=rng.integers(0, 255, (8, 8, 3), dtype=np.uint8),
                           mask=np.full((8, 8), 255, np.uint8), reflection=np.zeros((8, 8, 3), np.uint8))


def test_reference_key_sees_code_weights_and_scene(bench_fit, tmp_path, monkeypatch):
    # a copy of the referenced code, so that a change to it can be made here
    src = Path(bench_fit.REPO) / "src" / "stillwave"
    repo = tmp_path / "repo"
    for rel in bench_fit.REFERENCE_CODE:
        q = src / rel
        dst = repo / "src" / "stillwave" / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(q, dst, ignore=shutil.ignore_patterns("__pycache__")) if q.is_dir() else shutil.copy(q, dst)
    monkeypatch.setattr(bench_fit, "REPO", repo)
    w = tmp_path / "w.bin"
    w.write_bytes(b"weights")
    bb = SimpleNamespace(name="hed", source=str(w))
    k0 = bench_fit.reference_key(_images(0), bb)
    assert bench_fit.reference_key(_images(0), bb) == k0
    assert bench_fit.reference_key(_images(1), bb) != k0  # another scene
    w.write_bytes(b"other weights")
    assert bench_fit.reference_key(_images(0), bb) != k0  # other DISTS weights
    w.write_bytes(b"weights")
    f = repo / "src" / "stillwave" / "fit" / "histogram.py"
    f.write_text(f.read_text() + "\n# changed\n")
    assert bench_fit.reference_key(_images(0), bb) != k0  # the histogram code changed
