"""The rebuilt network agrees with Google's TFLite runtime on the ADE20K model."""

from __future__ import annotations

import numpy as np
import pytest

from stillwave_train.segment.tflite_import import read_tflite, state_dict_from_tflite


def test_flatbuffer_reader_sees_the_graph(tflite_path):
    m = read_tflite(tflite_path)
    kinds = [op.kind for op in m.ops]
    assert kinds.count("CONV_2D") + kinds.count("DEPTHWISE_CONV_2D") == 60  # stem, 17 blocks, ASPP 3, decoder 5, logits
    assert kinds[-1] == "ARG_MAX"
    assert m.tensors[m.inputs[0]].shape == (1, 512, 512, 3)
    # The atrous blocks of the output-stride-16 backbone.
    dil = [op.options["dilation"] for op in m.ops if op.kind == "DEPTHWISE_CONV_2D"]
    assert dil.count((2, 2)) == 3


def test_state_dict_fits_the_network(tflite_path):
    import torch

    from stillwave_train.segment.deeplab import DeepLabV3MobileNetV2

    sd, facts = state_dict_from_tflite(tflite_path)
    net = DeepLabV3MobileNetV2()
    ours = net.state_dict()
    assert set(sd) == set(ours)
    for k, v in sd.items():
        assert tuple(v.shape) == tuple(ours[k].shape), k
    assert all(not r["align_corners"] and not r["half_pixel_centers"] for r in facts["resize"])
    assert facts["low_level_tensor"] == "MobilenetV2/expanded_conv_2/depthwise/Relu6"
    net.load_state_dict({k: torch.from_numpy(v) for k, v in sd.items()})


def test_dequantisation_uses_scale_and_zero_point(tflite_path):
    m = read_tflite(tflite_path)
    t = m.by_name("MobilenetV2/Conv/weights_quant/FakeQuantWithMinMaxVars")
    w = t.dequantized()
    q = t.data.astype(np.float32)
    np.testing.assert_allclose(w, (q - t.zero_point[0]) * t.scale[0], rtol=1e-6)


def test_rejects_a_file_that_is_not_tflite(tmp_path):
    from stillwave.errors import InputError

    f = tmp_path / "x.tflite"
    f.write_bytes(b"not a model at all")
    with pytest.raises(InputError):
        read_tflite(f)


@pytest.mark.slow
def test_class_map_agrees_with_tflite_runtime(tflite_path, photo_paths):
    pytest.importorskip("ai_edge_litert.interpreter", reason="PyPI ai-edge-litert (dev extra) is not installed")
    import torch

    from stillwave.io import load_photo
    from stillwave_train.segment.tflite_import import RuntimeComparison, build_ade20k, simulate_activation_quantization

    net = build_ade20k(tflite_path)
    _, facts = state_dict_from_tflite(tflite_path)
    s, z = facts["act_quant"]["classifier"]
    cmp = RuntimeComparison(net, tflite_path)
    agree, agree_q = [], []
    for p in photo_paths:
        x, ours, ref = cmp.compare(load_photo(p))
        agree.append(float((ours == ref).mean()))
        # The same weights with every activation rounded to the graph's uint8 grid.
        hooks = simulate_activation_quantization(net, facts)
        try:
            with torch.inference_mode():
                lg = net.upsample(net(x), (512, 512))
                lg = (torch.clamp(torch.round(lg / s) + z, 0, 255) - z) * s
        finally:
            for h in hooks:
                h.remove()
        agree_q.append(float((lg[0].argmax(0).numpy() == ref).mean()))
    # All photos have 512x512 pixels, so the mean is the share of all pixels.
    assert np.mean(agree) >= 0.95, f"agreement {np.mean(agree):.4f} per photo {np.round(agree, 4)}"
    assert min(agree) >= 0.90, f"worst photo agrees on {min(agree):.4f}"
    # Measured: float 97.8% mean (92.6% worst, plasma-DarkestHour); quantisation-simulating 98.7% (97.8% worst).
    assert min(agree_q) >= 0.95, f"quantisation-simulating agreement per photo {np.round(agree_q, 4)}"
