"""Read the public MOSAIC R4 TFLite model (shared/models/mosaic_r4_ade20k31_uint8.tflite) into
our PyTorch network (stillwave.segment.mosaic.MosaicR4): the start of fine-tuning.

The flatbuffer is parsed by tflite_import.read_tflite. The graph's convolutions (CONV_2D and
DEPTHWISE_CONV_2D, in operator order) are mapped one by one onto
stillwave.segment.mosaic.conv_layers(net), checking each one's weight shape, kernel, stride,
dilation, padding and activation against the layer it fills; the other ops (ADD, SPLIT,
CONCATENATION, AVERAGE_POOL_2D, RESIZE_BILINEAR, QUANTIZE, ARG_MAX) carry no weights and are
checked for what the network assumes (pool sizes, resize alignment). uint8 weights are
dequantised as scale * (q - zero_point), int32 biases as scale * q.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stillwave.errors import InputError
from stillwave.provenance import sha256_file

from .tflite_import import _conv_weight, read_tflite

__all__ = ["MOSAIC_SHA256", "DEFAULT_MOSAIC", "mosaic_state_dict", "build_mosaic", "build_mosaic_water", "MosaicRuntime"]

#: sha256 of mosaic_r4_ade20k31_uint8.tflite (shared/models/SOURCE.md).
MOSAIC_SHA256 = "da8b3822a22fde45ecaf0ff32022287eff58b500096971b04f3c1b292da66a3c"
DEFAULT_MOSAIC = Path(__file__).resolve().parents[3] / ".." / "shared" / "models" / "mosaic_r4_ade20k31_uint8.tflite"


def mosaic_state_dict(path: str | Path = DEFAULT_MOSAIC, *, check_sha256: bool = True) -> dict[str, np.ndarray]:
    """float32 weights of MosaicR4 by parameter name, from the TFLite file."""
    import torch

    from stillwave.segment.mosaic import MosaicR4, conv_layers

    path = Path(path)
    if check_sha256 and sha256_file(path) != MOSAIC_SHA256:
        raise InputError(f"{path} is not the expected MOSAIC R4 model (sha256 mismatch); see shared/models/SOURCE.md")
    m = read_tflite(path)
    ops = [op for op in m.ops if op.kind in ("CONV_2D", "DEPTHWISE_CONV_2D")]
    layers = conv_layers(MosaicR4())
    if len(ops) != len(layers):
        raise InputError(f"{path}: {len(ops)} convolutions in the graph, the network has {len(layers)}")
    sd: dict[str, np.ndarray] = {}
    for op, (name, conv) in zip(ops, layers):
        dw = op.kind == "DEPTHWISE_CONV_2D"
        w = _conv_weight(m.tensors[op.inputs[1]], dw)
        b = m.tensors[op.inputs[2]].dequantized().astype(np.float32)
        want = tuple(conv.weight.shape)
        o = op.options
        facts = (w.shape, (o["stride"][0], o["dilation"][0], o["padding"], o["act"]), dw)
        ours = (want, (conv.s, conv.d, "SAME", conv.act), conv.groups > 1)
        if facts != ours:
            raise InputError(f"{path}: op for {name} is {facts}, the network expects {ours}")
        sd[name + ".weight"] = w.astype(np.float32)
        sd[name + ".bias"] = b
    # What the weight-free ops must be for the network to compute the same thing.
    pools = [op.options["filter"][0] for op in m.ops if op.kind == "AVERAGE_POOL_2D"]
    if pools != [8, 4, 2]:
        raise InputError(f"{path}: pyramid pools {pools}, expected [8, 4, 2]")
    for op in m.ops:
        if op.kind == "RESIZE_BILINEAR" and (op.options.get("align_corners") or op.options.get("half_pixel_centers")):
            raise InputError(f"{path}: a resize with {op.options}; the network uses TF's legacy alignment")
    inp = m.tensors[m.inputs[0]]
    if not (abs(float(inp.scale[0]) - 1 / 127.5) < 1e-6 and int(inp.zero_point[0]) == 128):
        raise InputError(f"{path}: input quantisation {inp.scale}, {inp.zero_point}; expected 1/127.5, 128")
    net = MosaicR4()
    net.load_state_dict({k: torch.from_numpy(v) for k, v in sd.items()})  # raises if a name is missing
    return sd


def build_mosaic(path: str | Path = DEFAULT_MOSAIC):
    """The 32-class MosaicR4 with weights dequantised from the TFLite model."""
    import torch

    from stillwave.segment.mosaic import MosaicR4

    net = MosaicR4()
    net.load_state_dict({k: torch.from_numpy(v) for k, v in mosaic_state_dict(path).items()})
    return net.eval()


def build_mosaic_water(path: str | Path = DEFAULT_MOSAIC):
    """MosaicWaterNet (water + sea log-odds) initialised from the TFLite model."""
    from stillwave.segment.mosaic import MosaicWaterNet

    net = MosaicWaterNet()
    net.mosaic.load_state_dict(build_mosaic(path).state_dict())
    return net.eval()


class MosaicRuntime:
    """The TFLite runtime (PyPI ai-edge-litert, for checking only) on the MOSAIC file:
    ``classes(im)`` -> (512, 512) int class map of a 512x512x3 uint8 image."""

    def __init__(self, path: str | Path = DEFAULT_MOSAIC):
        from ai_edge_litert.interpreter import Interpreter

        self.it = Interpreter(model_path=str(path), num_threads=1)
        self.it.allocate_tensors()
        self._in = self.it.get_input_details()[0]["index"]
        self._out = self.it.get_output_details()[0]["index"]

    def classes(self, im: np.ndarray) -> np.ndarray:
        self.it.set_tensor(self._in, np.ascontiguousarray(im[None], dtype=np.uint8))
        self.it.invoke()
        return np.array(self.it.get_tensor(self._out)[0])
