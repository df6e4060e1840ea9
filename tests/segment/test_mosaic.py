"""MOSAIC R4 rebuilt in PyTorch (stillwave.segment.mosaic) and read from the public TFLite file
(stillwave_train.segment.mosaic_import): the graph's facts, the mapping, the agreement with
Google's TFLite runtime on real photos, the water head, and the ONNX path the pipeline runs."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from stillwave.segment.mosaic import MosaicR4, MosaicWaterNet, conv_layers

from .conftest import SHARED

MOSAIC = SHARED / "models" / "mosaic_r4_ade20k31_uint8.tflite"


@pytest.fixture
def mosaic_path():
    if not MOSAIC.is_file():
        pytest.skip(f"the MOSAIC TFLite model is not here ({MOSAIC}); it lives in the development share only")
    return MOSAIC


@pytest.mark.parametrize("h,w", [(512, 512), (256, 384), (300, 200)])
def test_shapes(h, w):
    net = MosaicR4().eval()
    with torch.inference_mode():
        y = net(torch.zeros(1, 3, h, w))
    assert y.shape == (1, 32, -(-h // 4), -(-w // 4))
    assert MosaicWaterNet().eval()(torch.zeros(1, 3, 256, 256)).shape == (1, 1, 64, 64)


def test_graph_maps_onto_the_network(mosaic_path):
    from stillwave_train.segment.mosaic_import import mosaic_state_dict
    from stillwave_train.segment.tflite_import import read_tflite

    m = read_tflite(mosaic_path)
    kinds = [op.kind for op in m.ops]
    assert kinds.count("CONV_2D") == 44 and kinds.count("DEPTHWISE_CONV_2D") == 23 and kinds[-1] == "ARG_MAX"
    sd = mosaic_state_dict(mosaic_path)
    ours = MosaicR4().state_dict()
    assert set(sd) == set(ours) and len(conv_layers(MosaicR4())) == 67
    for k, v in sd.items():
        assert tuple(v.shape) == tuple(ours[k].shape), k
    # dequantised as scale * (q - zero point)
    op = next(o for o in m.ops if o.kind == "CONV_2D")
    t = m.tensors[op.inputs[1]]
    np.testing.assert_allclose(sd["stem.weight"], ((t.data.astype(np.float32) - t.zero_point[0]) * t.scale[0]).transpose(0, 3, 1, 2),
                               rtol=1e-6)


def test_wrong_file_is_refused(tmp_path, tflite_path):
    from stillwave.errors import InputError
    from stillwave_train.segment.mosaic_import import mosaic_state_dict

    with pytest.raises(InputError, match="sha256"):
        mosaic_state_dict(tflite_path)
    with pytest.raises(InputError, match="convolutions|expects"):
        mosaic_state_dict(tflite_path, check_sha256=False)  # the DeepLab graph does not fit


def test_class_map_agrees_with_tflite_runtime(mosaic_path, photo_paths):
    pytest.importorskip("ai_edge_litert.interpreter", reason="PyPI ai-edge-litert (dev extra) is not installed")
    import cv2

    from stillwave.io import load_photo
    from stillwave_train.segment.mosaic_import import MosaicRuntime, build_mosaic

    net, rt = build_mosaic(mosaic_path), MosaicRuntime(mosaic_path)
    agree, water = [], []
    for p in photo_paths[::3]:
        im = cv2.resize(load_photo(p), (512, 512), interpolation=cv2.INTER_AREA)
        ref = rt.classes(im)
        x = torch.from_numpy((im.astype(np.float32) - 128) / 127.5).permute(2, 0, 1)[None]
        with torch.inference_mode():
            ours = net.upsample(net(x), (512, 512))[0].argmax(0).numpy()
        agree.append(float((ours == ref).mean()))
        water.append(float((np.isin(ours, (22, 27)) == np.isin(ref, (22, 27))).mean()))
    # Measured on all 13 photos: 95.5% mean, 72.3% worst (plasma-ColdRipple: fog, near-ties
    # that the uint8 runtime rounds differently); water vs not 96.7% mean.
    assert np.mean(agree) >= 0.93, np.round(agree, 4)
    assert np.mean(water) >= 0.95, np.round(water, 4)


def test_water_head_is_p_water_plus_sea_with_the_pipelines_input():
    from stillwave.segment.build import build_random_water

    net = build_random_water(3, arch="mosaic")
    x = torch.randn(2, 3, 128, 128)
    with torch.inference_mode():
        p = torch.softmax(net.mosaic(x * (128 / 127.5)), 1)
        want = p[:, 22] + p[:, 27]
        got = torch.sigmoid(net(x))[:, 0]
    torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-4)


def test_build_water_tells_the_architecture_from_the_names(tmp_path):
    from stillwave.errors import InputError
    from stillwave.segment.build import build_random_water, build_water, save_water_weights

    net = build_random_water(1, arch="mosaic")
    f = tmp_path / "m.safetensors"
    save_water_weights(net, f, half=False)
    back = build_water(f)
    assert isinstance(back, MosaicWaterNet)
    x = torch.randn(1, 3, 128, 128)
    with torch.inference_mode():
        torch.testing.assert_close(back(x), net(x))
    from safetensors.torch import save_file

    g = tmp_path / "other.safetensors"
    save_file({"encoder.w": torch.zeros(2)}, str(g))
    with pytest.raises(InputError, match="no known network"):
        build_water(g)


def test_onnx_runtime_agrees_with_torch():
    pytest.importorskip("onnxruntime")
    from stillwave.segment.build import build_random_water
    from stillwave.segment.infer import NetPredictor

    net = build_random_water(2, arch="mosaic")
    with torch.no_grad():  # smaller random weights: logits of a sane size
        for p in net.parameters():
            p.mul_(0.5)
    patches = np.random.default_rng(0).integers(0, 255, (2, 512, 512, 3), dtype=np.uint8)
    a = NetPredictor(net, backend="onnxruntime", threads=1).logits(patches)
    b = NetPredictor(net, backend="torch", threads=1).logits(patches)
    assert a.shape == (2, 128, 128)
    np.testing.assert_allclose(a, b, atol=1e-3 * max(1.0, float(np.abs(b).max())))
