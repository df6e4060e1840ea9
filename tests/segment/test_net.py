"""Shapes and determinism of the networks, TF's legacy bilinear resize, and the shipped weights'
record. The DeepLab water head is the training code's (stillwave_train.segment.deeplab: the
baseline and teacher); the program's network is MOSAIC (tests/segment/test_mosaic.py)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from stillwave.segment.build import build_random_water
from stillwave.segment.net import tf_resize_bilinear
from stillwave_train.segment.deeplab import WaterNet


def _random_deeplab(seed: int) -> WaterNet:
    """The DeepLab water head with random weights, deterministic in `seed` (as build_random_water)."""
    g = torch.Generator().manual_seed(seed)
    net = WaterNet()
    with torch.no_grad():
        for p in net.parameters():
            fan = max(1, p[0].numel()) if p.ndim > 1 else 1
            p.copy_(torch.randn(p.shape, generator=g) * (1.0 / fan) ** 0.5 if p.ndim > 1 else torch.zeros(p.shape))
    return net.eval()


@pytest.mark.parametrize("h,w", [(64, 64), (65, 47), (96, 128)])
def test_shapes(h, w):
    net = _random_deeplab(0)
    x = torch.randn(2, 3, h, w)
    with torch.inference_mode():
        lg = net(x)
        p = net.probability(x)
        cls = net.deeplab(x)
    assert lg.shape == (2, 1, -(-h // 4), -(-w // 4))
    assert cls.shape == (2, 32, -(-h // 4), -(-w // 4))
    assert p.shape == (2, h, w)
    assert float(p.min()) >= 0 and float(p.max()) <= 1


def test_deterministic():
    x = torch.randn(1, 3, 64, 80, generator=torch.Generator().manual_seed(1))
    a, b = build_random_water(3), build_random_water(3)
    with torch.inference_mode():
        ya, yb, ya2 = a(x), b(x), a(x)
    assert torch.equal(ya, yb) and torch.equal(ya, ya2)
    with torch.inference_mode():
        yc = build_random_water(4)(x)
    assert not torch.equal(ya, yc)


def test_water_head_is_the_water_probability_of_the_classes():
    net = _random_deeplab(0)
    x = torch.randn(1, 3, 64, 64)
    with torch.inference_mode():
        logits = net.deeplab(x)
        p_ref = torch.softmax(logits, 1)[:, [22, 27]].sum(1)
        p = torch.sigmoid(net(x))[:, 0]
    torch.testing.assert_close(p, p_ref, rtol=1e-4, atol=1e-5)


def test_tf_legacy_resize_matches_formula():
    x = torch.arange(12, dtype=torch.float32).reshape(1, 1, 3, 4)
    y = tf_resize_bilinear(x, (6, 8)).numpy()[0, 0]
    xn = x.numpy()[0, 0]
    for i in range(6):
        for j in range(8):
            sy, sx = i * 3 / 6, j * 4 / 8
            y0, x0 = int(np.floor(sy)), int(np.floor(sx))
            y1, x1 = min(y0 + 1, 2), min(x0 + 1, 3)
            fy, fx = sy - y0, sx - x0
            ref = (xn[y0, x0] * (1 - fx) + xn[y0, x1] * fx) * (1 - fy) + (xn[y1, x0] * (1 - fx) + xn[y1, x1] * fx) * fy
            assert abs(y[i, j] - ref) < 1e-5


def test_bad_weights_file_is_a_user_error(tmp_path):
    from stillwave.errors import InputError
    from stillwave.segment.build import build_water

    f = tmp_path / "w.safetensors"
    f.write_bytes(b"\x00" * 16)
    with pytest.raises(InputError):
        build_water(f)


def test_shipped_weights_are_recorded():
    import hashlib
    import json

    from stillwave.segment.build import WATER_RECORD, WATER_WEIGHTS, WEIGHTS_DIR

    if not WATER_WEIGHTS.is_file():
        pytest.skip("no shipped segmentation weights in this checkout")
    rec = json.loads(WATER_RECORD.read_text())
    data = WATER_WEIGHTS.read_bytes()
    assert hashlib.sha256(data).hexdigest() == rec["sha256"]
    assert len(data) == rec["bytes"] <= 10 * 1024 * 1024
    assert rec["command"].startswith("python -m stillwave_train.segment.train --arch mosaic") and len(rec["git_commit"]) == 40
    notice = (WEIGHTS_DIR / "segment_NOTICE").read_text()
    assert "Apache License" in notice and "mlcommons/mobile_open" in notice
    assert (WEIGHTS_DIR / "segment_LICENSE-Apache-2.0.txt").is_file()
