"""Read TFLite models: the flatbuffer reader (also mosaic_import's) and the public ADE20K
DeepLabV3-MobileNetV2 model mapped onto stillwave_train.segment.deeplab.

The flatbuffer is parsed here with a few lines of our own (no TensorFlow, no flatbuffers
package): we need the tensors (shape, quantisation, constant data) and each operator's
options (stride, padding, dilation, activation, align_corners). Every uint8 weight is
dequantised as ``scale * (q - zero_point)``; int32 biases as ``scale * q``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stillwave.errors import InputError
from stillwave.provenance import sha256_file

__all__ = ["TFLiteModel", "QTensor", "Op", "read_tflite", "state_dict_from_tflite", "simulate_activation_quantization",
           "ADE20K_SHA256", "build_ade20k", "build_water_from_tflite", "RuntimeComparison", "AGREEMENT_SIZE"]

#: sha256 of deeplabv3_mnv2_ade20k_uint8.tflite (shared/models/SOURCE.md).
ADE20K_SHA256 = "2d58c681d81b5e181816b81cc815b82edf3daad905b4d7d35afade80aee93b5f"

_TYPES = {0: np.float32, 1: np.float16, 2: np.int32, 3: np.uint8, 4: np.int64, 9: np.int8, 7: np.int16}
_BUILTIN = {0: "ADD", 1: "AVERAGE_POOL_2D", 2: "CONCATENATION", 3: "CONV_2D", 4: "DEPTHWISE_CONV_2D",
            23: "RESIZE_BILINEAR", 56: "ARG_MAX", 22: "RESHAPE", 6: "DEQUANTIZE", 114: "QUANTIZE"}
_ACT = {0: None, 1: "relu", 3: "relu6"}


class _Table:
    """A flatbuffer table: ``field(i)`` gives the absolute position of field i, or None."""

    __slots__ = ("buf", "pos", "vt", "vtlen")

    def __init__(self, buf: bytes, pos: int):
        self.buf, self.pos = buf, pos
        self.vt = pos - struct.unpack_from("<i", buf, pos)[0]
        self.vtlen = struct.unpack_from("<H", buf, self.vt)[0]

    def field(self, i: int) -> int | None:
        o = 4 + 2 * i
        if o >= self.vtlen:
            return None
        off = struct.unpack_from("<H", self.buf, self.vt + o)[0]
        return self.pos + off if off else None

    def scalar(self, i: int, fmt: str, default=0):
        p = self.field(i)
        return struct.unpack_from("<" + fmt, self.buf, p)[0] if p is not None else default

    def _target(self, i: int) -> int | None:
        p = self.field(i)
        return None if p is None else p + struct.unpack_from("<I", self.buf, p)[0]

    def table(self, i: int) -> "_Table | None":
        t = self._target(i)
        return None if t is None else _Table(self.buf, t)

    def vector(self, i: int, dtype) -> np.ndarray:
        t = self._target(i)
        if t is None:
            return np.zeros(0, dtype)
        n = struct.unpack_from("<I", self.buf, t)[0]
        return np.frombuffer(self.buf, dtype=np.dtype(dtype).newbyteorder("<"), count=n, offset=t + 4)

    def tables(self, i: int) -> list["_Table"]:
        t = self._target(i)
        if t is None:
            return []
        n = struct.unpack_from("<I", self.buf, t)[0]
        out = []
        for k in range(n):
            e = t + 4 + 4 * k
            out.append(_Table(self.buf, e + struct.unpack_from("<I", self.buf, e)[0]))
        return out

    def string(self, i: int) -> str:
        t = self._target(i)
        if t is None:
            return ""
        n = struct.unpack_from("<I", self.buf, t)[0]
        return self.buf[t + 4 : t + 4 + n].decode("utf-8")


@dataclass
class QTensor:
    """One tensor of the graph. ``data`` is the raw constant (None for activations)."""

    index: int
    name: str
    shape: tuple[int, ...]
    dtype: type
    scale: np.ndarray
    zero_point: np.ndarray
    data: np.ndarray | None

    def dequantized(self) -> np.ndarray:
        """float32 values of a constant tensor (weights: uint8, biases: int32)."""
        if self.data is None:
            raise ValueError(f"tensor {self.name} is not a constant")
        q = self.data.astype(np.float32)
        if self.scale.size == 0:
            return q
        dim = 0 if self.scale.size > 1 else None
        s = self.scale.astype(np.float32)
        z = self.zero_point.astype(np.float32)
        if dim is not None:
            shp = [1] * q.ndim
            shp[0] = -1
            s, z = s.reshape(shp), z.reshape(shp)
        return (q - z) * s


@dataclass
class Op:
    kind: str
    inputs: list[int]
    outputs: list[int]
    options: dict = field(default_factory=dict)


@dataclass
class TFLiteModel:
    tensors: list[QTensor]
    ops: list[Op]
    inputs: list[int]
    outputs: list[int]

    def by_name(self, name: str) -> QTensor:
        for t in self.tensors:
            if t.name == name:
                return t
        raise KeyError(name)


def _options(kind: str, t: _Table | None) -> dict:
    if t is None:
        return {}
    if kind == "CONV_2D":
        return dict(padding="SAME" if t.scalar(0, "b") == 0 else "VALID", stride=(t.scalar(2, "i", 1), t.scalar(1, "i", 1)),
                    act=_ACT.get(t.scalar(3, "b")), dilation=(t.scalar(5, "i", 1), t.scalar(4, "i", 1)))
    if kind == "DEPTHWISE_CONV_2D":
        return dict(padding="SAME" if t.scalar(0, "b") == 0 else "VALID", stride=(t.scalar(2, "i", 1), t.scalar(1, "i", 1)),
                    multiplier=t.scalar(3, "i", 1), act=_ACT.get(t.scalar(4, "b")),
                    dilation=(t.scalar(6, "i", 1), t.scalar(5, "i", 1)))
    if kind == "RESIZE_BILINEAR":
        return dict(align_corners=bool(t.scalar(2, "B")), half_pixel_centers=bool(t.scalar(3, "B")))
    if kind == "AVERAGE_POOL_2D":
        return dict(padding="SAME" if t.scalar(0, "b") == 0 else "VALID", stride=(t.scalar(2, "i", 1), t.scalar(1, "i", 1)),
                    filter=(t.scalar(4, "i", 1), t.scalar(3, "i", 1)), act=_ACT.get(t.scalar(5, "b")))
    if kind in ("ADD", "CONCATENATION"):
        return dict(act=_ACT.get(t.scalar(0 if kind == "ADD" else 1, "b")), axis=t.scalar(0, "i") if kind == "CONCATENATION" else None)
    return {}


def read_tflite(path: str | Path) -> TFLiteModel:
    """Parse a TFLite flatbuffer (schema v3) into tensors and operators."""
    path = Path(path)
    try:
        buf = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read TFLite model {path}: {e.strerror}") from None
    if len(buf) < 8 or buf[4:8] != b"TFL3":
        raise InputError(f"{path} is not a TFLite flatbuffer (no TFL3 identifier)")
    model = _Table(buf, struct.unpack_from("<I", buf, 0)[0])
    buffers = [b.vector(0, np.uint8) for b in model.tables(4)]
    codes = []
    for c in model.tables(1):
        code = max(int(c.scalar(0, "b")), int(c.scalar(3, "i")))
        codes.append(_BUILTIN.get(code, f"OP{code}"))
    sub = model.tables(2)[0]
    tensors = []
    for i, t in enumerate(sub.tables(0)):
        shape = tuple(int(s) for s in t.vector(0, np.int32))
        dtype = _TYPES.get(int(t.scalar(1, "b")), np.uint8)
        q = t.table(4)
        scale = q.vector(2, np.float32).copy() if q else np.zeros(0, np.float32)
        zp = q.vector(3, np.int64).copy() if q else np.zeros(0, np.int64)
        raw = buffers[t.scalar(2, "I")] if t.scalar(2, "I") < len(buffers) else np.zeros(0, np.uint8)
        data = raw.view(dtype).reshape(shape).copy() if raw.size else None
        tensors.append(QTensor(i, t.string(3), shape, dtype, scale, zp, data))
    ops = []
    for o in sub.tables(3):
        kind = codes[o.scalar(0, "I")]
        ops.append(Op(kind, [int(x) for x in o.vector(1, np.int32)], [int(x) for x in o.vector(2, np.int32)],
                      _options(kind, o.table(4))))
    return TFLiteModel(tensors, ops, [int(x) for x in sub.vector(1, np.int32)], [int(x) for x in sub.vector(2, np.int32)])


# --- mapping onto stillwave_train.segment.deeplab.DeepLabV3MobileNetV2 ---------------------

def _conv_weight(t: QTensor, depthwise: bool) -> np.ndarray:
    w = t.dequantized()  # TFLite: conv (O, kh, kw, I); depthwise (1, kh, kw, C)
    if depthwise:
        return np.ascontiguousarray(w.transpose(3, 0, 1, 2))  # (C, 1, kh, kw)
    return np.ascontiguousarray(w.transpose(0, 3, 1, 2))  # (O, I, kh, kw)


def state_dict_from_tflite(path: str | Path, *, check_sha256: bool = True) -> tuple[dict[str, np.ndarray], dict]:
    """Weights for ``DeepLabV3MobileNetV2`` (float32 numpy arrays by parameter name) and the
    graph facts the network relies on (strides, dilations, align_corners), checked against
    the flatbuffer, plus the activation quantisation of each layer output (for the
    quantisation-simulating reference mode used to compare with the TFLite runtime)."""
    if check_sha256 and sha256_file(path) != ADE20K_SHA256:
        raise InputError(f"{path} is not the expected ADE20K model (sha256 mismatch); see shared/models/SOURCE.md")
    m = read_tflite(path)
    convs = [op for op in m.ops if op.kind in ("CONV_2D", "DEPTHWISE_CONV_2D")]
    sd: dict[str, np.ndarray] = {}
    facts: dict = {"layers": {}, "act_quant": {}}

    def put(prefix: str, op: Op) -> None:
        w, b = m.tensors[op.inputs[1]], m.tensors[op.inputs[2]]
        sd[prefix + ".weight"] = _conv_weight(w, op.kind == "DEPTHWISE_CONV_2D")
        sd[prefix + ".bias"] = b.dequantized().astype(np.float32)
        out = m.tensors[op.outputs[0]]
        facts["layers"][prefix] = {k: op.options.get(k) for k in ("stride", "dilation", "padding", "act")}
        facts["act_quant"][prefix] = (float(out.scale[0]), int(out.zero_point[0]))

    name_of = {}
    for op in convs:
        wname = m.tensors[op.inputs[1]].name
        name_of[wname.split("/weights_quant")[0].split("/Conv2D_bias")[0]] = op
    # Backbone.
    put("backbone.stem", name_of["MobilenetV2/Conv"])
    put("backbone.blocks.0.dw", name_of["MobilenetV2/expanded_conv/depthwise"])
    put("backbone.blocks.0.project", name_of["MobilenetV2/expanded_conv/project"])
    for i in range(1, 17):
        base = f"MobilenetV2/expanded_conv_{i}"
        put(f"backbone.blocks.{i}.expand", name_of[base + "/expand"])
        put(f"backbone.blocks.{i}.dw", name_of[base + "/depthwise"])
        put(f"backbone.blocks.{i}.project", name_of[base + "/project"])
    # ASPP (image pooling + 1x1) and decoder.
    put("aspp.pool_conv", name_of["image_pooling"])
    put("aspp.conv0", name_of["aspp0"])
    put("aspp.project", name_of["concat_projection"])
    put("decoder.feature_proj", name_of["decoder/feature_projection0"])
    put("decoder.dw0", name_of["decoder/decoder_conv0_depthwise"])
    put("decoder.pw0", name_of["decoder/decoder_conv0_pointwise"])
    put("decoder.dw1", name_of["decoder/decoder_conv1_depthwise"])
    put("decoder.pw1", name_of["decoder/decoder_conv1_pointwise"])
    put("classifier", name_of["logits/semantic"])
    facts["resize"] = [op.options for op in m.ops if op.kind == "RESIZE_BILINEAR"]
    facts["low_level_tensor"] = m.tensors[name_of["decoder/feature_projection0"].inputs[0]].name
    # Residual adds and the input quantisation, for the reference mode.
    facts["add_quant"] = {m.tensors[op.outputs[0]].name: (float(m.tensors[op.outputs[0]].scale[0]), int(m.tensors[op.outputs[0]].zero_point[0]))
                          for op in m.ops if op.kind == "ADD"}
    inp = m.tensors[m.inputs[0]]
    facts["input_quant"] = (float(inp.scale[0]), int(inp.zero_point[0]))
    return sd, facts


def build_ade20k(tflite_path: str | Path):
    """The 32-class ADE20K network (deeplab.DeepLabV3MobileNetV2) with weights
    dequantised from the TFLite model."""
    import torch

    from .deeplab import DeepLabV3MobileNetV2

    sd, _ = state_dict_from_tflite(tflite_path)
    net = DeepLabV3MobileNetV2()
    net.load_state_dict({k: torch.from_numpy(v) for k, v in sd.items()})
    return net.eval()


def build_water_from_tflite(tflite_path: str | Path):
    """The water head (deeplab.WaterNet) initialised from the ADE20K model: bench/segment.py's
    baseline and the teacher of its held-out composites' sky water."""
    from .deeplab import WaterNet

    net = WaterNet()
    net.deeplab.load_state_dict(build_ade20k(tflite_path).state_dict())
    return net.eval()


def simulate_activation_quantization(net, facts: dict):
    """Make a DeepLabV3MobileNetV2 round every activation to the TFLite graph's uint8 grid
    (scale, zero point of each layer output, residual sum, pooled and resized tensor), with
    forward hooks. The float network then reproduces the quantised runtime much more
    closely; used only to check the importer. -> a list of hook handles (``.remove()``)."""
    import torch

    def fq(s: float, z: int):
        def f(t):
            return (torch.clamp(torch.round(t / s) + z, 0, 255) - z) * s
        return f

    handles = []
    mods = dict(net.named_modules())
    for name, (s, z) in facts["act_quant"].items():
        q = fq(s, z)
        handles.append(mods[name].register_forward_hook(lambda m, i, o, q=q: q(o)))
    for tname, (s, z) in facts["add_quant"].items():
        # "MobilenetV2/expanded_conv_<i>/add"
        i = int(tname.split("expanded_conv_")[1].split("/")[0])
        q = fq(s, z)
        blk = mods[f"backbone.blocks.{i}"]

        def hook(m, inp, out, q=q):
            if isinstance(out, tuple):
                return (q(out[0]), out[1])
            return q(out)

        handles.append(blk.register_forward_hook(hook))
    # Bilinear resizes keep their input's grid in TFLite: round their outputs again.
    proj_q = fq(*facts["act_quant"]["aspp.project"])
    orig_dec = net.decoder.forward

    def dec_forward(x, low, _orig=orig_dec):
        from stillwave.segment.net import tf_resize_bilinear

        up = proj_q(tf_resize_bilinear(x, low.shape[-2:]))
        y = torch.cat([up, net.decoder.feature_proj(low)], dim=1)
        d = net.decoder
        return d.pw1(d.dw1(d.pw0(d.dw0(y))))

    net.decoder.forward = dec_forward
    handles.append(_Restore(net.decoder, "forward", orig_dec))
    return handles


class _Restore:
    def __init__(self, obj, attr, value):
        self.obj, self.attr, self.value = obj, attr, value

    def remove(self):
        setattr(self.obj, self.attr, self.value)


#: Side of the square input on which the rebuilt network is compared with the TFLite runtime.
AGREEMENT_SIZE = 512


class RuntimeComparison:
    """The rebuilt network and the TFLite runtime (PyPI ``ai-edge-litert``) on the same photos.

    ``compare(photo)`` -> (net input (1, 3, S, S) tensor, our class map (S, S), the runtime's
    class map (S, S)) for the photo resized to S = AGREEMENT_SIZE; the test and
    bench/segment.py measure the agreement with it."""

    def __init__(self, net, tflite_path: str | Path):
        from ai_edge_litert.interpreter import Interpreter

        self.net = net
        self.interpreter = Interpreter(model_path=str(tflite_path), num_threads=1)
        self.interpreter.allocate_tensors()
        self._in = self.interpreter.get_input_details()[0]["index"]
        self._out = self.interpreter.get_output_details()[0]["index"]

    def compare(self, photo: np.ndarray):
        import torch
        from PIL import Image

        s = AGREEMENT_SIZE
        im = np.asarray(Image.fromarray(photo).resize((s, s), Image.BILINEAR))
        self.interpreter.set_tensor(self._in, im[None])
        self.interpreter.invoke()
        ref = self.interpreter.get_tensor(self._out)[0]
        x = torch.from_numpy((im.astype(np.float32) - 128) / 128).permute(2, 0, 1)[None]
        with torch.inference_mode():
            ours = self.net.upsample(self.net(x), (s, s))[0].argmax(0).numpy()
        return x, ours, ref
