"""The ONNX Runtime backend of NetPredictor computes what the PyTorch reference computes."""

from __future__ import annotations

import numpy as np
import pytest

from stillwave.segment.build import build_random_water, build_water
from stillwave.segment.infer import NetPredictor, onnx_bytes, onnxruntime_available

pytestmark = pytest.mark.skipif(not onnxruntime_available(), reason="onnxruntime/onnx are not installed (torch backend only)")


def _patches(n: int, size: int = 512, seed: int = 0) -> np.ndarray:
    """Smooth random 'photos' (sky over water-like bands) rather than white noise."""
    import cv2

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        small = rng.integers(0, 256, (8, 8, 3), dtype=np.uint8)
        im = cv2.resize(small, (size, size), interpolation=cv2.INTER_CUBIC)
        im = np.clip(im.astype(np.int16) + rng.integers(-8, 9, im.shape), 0, 255).astype(np.uint8)
        out.append(im)
    return np.stack(out)


@pytest.fixture(scope="module")
def shipped():
    return build_water()


@pytest.fixture(scope="module")
def patches():
    return _patches(3)


def test_onnx_backend_agrees_with_torch(shipped, patches):
    ref = NetPredictor(shipped, backend="torch")(patches)
    got = NetPredictor(shipped, backend="onnxruntime", threads=2)(patches)
    assert got.shape == ref.shape == (3, 512, 512) and got.dtype == np.float32
    assert float(np.abs(got - ref).max()) < 1e-4
    assert float(((got >= 0.5) == (ref >= 0.5)).mean()) >= 0.999


def test_onnx_backend_is_deterministic_and_independent_of_batching(shipped, patches):
    p2 = NetPredictor(shipped, backend="onnxruntime", threads=2)
    a, b = p2(patches), p2(patches[::-1])[::-1]
    p1 = NetPredictor(shipped, backend="onnxruntime", threads=1)
    c = np.concatenate([p1(patches[i : i + 1]) for i in range(len(patches))])
    assert np.array_equal(a, b) and np.array_equal(a, c)


def test_onnx_backend_other_patch_size():
    net = build_random_water(3)
    x = _patches(2, size=128, seed=2)
    ref = NetPredictor(net, backend="torch")(x)
    got = NetPredictor(net, backend="onnxruntime")(x)
    assert got.shape == (2, 128, 128)
    assert float(np.abs(got - ref).max()) < 1e-4


def test_exported_graph_is_lean(tmp_path):
    """After ONNX Runtime's constant folding: no runtime shape arithmetic, gathers or boolean
    indexing, one Resize per pyramid map and decoder step (3 + 2), and only the four stride-2
    convolutions keep an explicit (asymmetric TF 'SAME') pad: the layout the speed was measured
    with (docs/SEGMENT.md)."""
    import onnx
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_BASIC
    so.optimized_model_filepath = str(tmp_path / "opt.onnx")
    ort.InferenceSession(onnx_bytes(build_random_water(0)), so, providers=["CPUExecutionProvider"])
    ops = [n.op_type for n in onnx.load(str(tmp_path / "opt.onnx")).graph.node]
    assert not {"Gather", "NonZero", "Shape"} & set(ops), sorted(set(ops))
    assert ops.count("Pad") <= 4 and ops.count("Resize") == 5 and ops.count("Conv") == 67


def test_unknown_backend_is_rejected(shipped):
    with pytest.raises(ValueError):
        NetPredictor(shipped, backend="tensorrt")


def test_auto_says_when_it_falls_back_to_torch(shipped, monkeypatch, recwarn):
    import stillwave.segment.infer as infer

    monkeypatch.setattr(infer, "onnxruntime_available", lambda: False)
    with pytest.warns(RuntimeWarning, match="onnxruntime is not installed"):
        assert NetPredictor(shipped).backend == "torch"
    recwarn.clear()
    NetPredictor(shipped, backend="torch")  # asked for: no warning
    assert not [w for w in recwarn if "not installed" in str(w.message)]
    monkeypatch.undo()
    recwarn.clear()
    assert NetPredictor(shipped).backend == "onnxruntime"
    assert not [w for w in recwarn if "not installed" in str(w.message)]
