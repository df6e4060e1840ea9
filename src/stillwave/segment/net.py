"""The building blocks of the segmentation network (stillwave.segment.mosaic): TF "SAME"
padding and TF's legacy bilinear resize (align_corners=False, half_pixel_centers=False), as in
the TFLite graphs the weights come from, so the imported weights compute what they were trained
to compute; the ADE20K class ids of water; the ONNX export helpers. Plain nn.Modules, no I/O.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["Conv", "tf_resize_bilinear", "static_input_sizes", "WATER_CLASSES", "NUM_CLASSES"]

NUM_CLASSES = 32
#: ADE20K ids in the 32-class model that count as water to start with: 22 water, 27 sea.
WATER_CLASSES = (22, 27)


def _same_amounts(h: int, w: int, k: int, stride: int, dilation: int) -> tuple[int, int]:
    """Total TF 'SAME' padding (rows, columns) of a k x k convolution on an h x w input."""
    ke = (k - 1) * dilation + 1
    ph = max((math.ceil(h / stride) - 1) * stride + ke - h, 0)
    pw = max((math.ceil(w / stride) - 1) * stride + ke - w, 0)
    return ph, pw


def _same_pad(x: torch.Tensor, k: int, stride: int, dilation: int) -> torch.Tensor:
    """TF 'SAME' padding: the extra pixel of an odd total goes to the bottom/right."""
    ph, pw = _same_amounts(x.shape[-2], x.shape[-1], k, stride, dilation)
    if ph == 0 and pw == 0:
        return x
    return F.pad(x, (pw // 2, pw - pw // 2, ph // 2, ph - ph // 2))


class Conv(nn.Conv2d):
    """Conv2d with TF 'SAME' padding and an optional ReLU/ReLU6 (BatchNorm is folded in)."""

    def __init__(self, cin: int, cout: int, k: int = 1, *, stride: int = 1, dilation: int = 1,
                 groups: int = 1, act: str | None = None):
        super().__init__(cin, cout, k, stride=stride, dilation=dilation, groups=groups, bias=True, padding=0)
        self.k, self.s, self.d, self.act = k, stride, dilation, act
        #: (h, w) of the input, set only while exporting to ONNX at a fixed size (static_input_sizes)
        self.export_hw: tuple[int, int] | None = None

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        pad = 0
        if self.k > 1:
            if self.export_hw is not None and torch.onnx.is_in_onnx_export():
                # Static sizes: the padding is a constant; an even split is the convolution's own
                # (symmetric) padding, so the exported graph has no Pad node for it.
                ph, pw = _same_amounts(*self.export_hw, self.k, self.s, self.d)
                if ph % 2 == 0 and pw % 2 == 0:
                    pad = (ph // 2, pw // 2)
                elif ph or pw:
                    x = F.pad(x, (pw // 2, pw - pw // 2, ph // 2, ph - ph // 2))
            else:
                x = _same_pad(x, self.k, self.s, self.d)
        y = F.conv2d(x, self.weight, self.bias, self.stride, pad, self.dilation, self.groups)
        if self.act == "relu6":
            return F.relu6(y)
        if self.act == "relu":
            return F.relu(y)
        return y


class _OnnxTFResize(torch.autograd.Function):
    """ONNX export of tf_resize_bilinear as one Resize node: ONNX's "asymmetric" coordinate
    transform (x_in = x_out * in / out, edges clamped) is TF's legacy bilinear resize. The
    traced gather formulation exported as Gather nodes on the full feature map, measured
    here at about 15% of ONNX Runtime's time per patch."""

    @staticmethod
    def forward(ctx, x, oh: int, ow: int):  # noqa: D102
        return _tf_resize_gather(x, oh, ow)

    @staticmethod
    def symbolic(g, x, oh: int, ow: int):  # noqa: D102
        shape = g.op("Shape", x)
        nc = g.op("Slice", shape, g.op("Constant", value_t=torch.tensor([0])), g.op("Constant", value_t=torch.tensor([2])))
        full = g.op("Concat", nc, g.op("Constant", value_t=torch.tensor([oh, ow], dtype=torch.int64)), axis_i=0)
        empty = g.op("Constant", value_t=torch.tensor([], dtype=torch.float32))
        return g.op("Resize", x, empty, empty, full, coordinate_transformation_mode_s="asymmetric", mode_s="linear",
                    nearest_mode_s="floor")


def tf_resize_bilinear(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """TF's legacy bilinear resize (align_corners=False, half_pixel_centers=False):
    output pixel i samples the input at i * in / out. Differentiable; (B, C, H, W)."""
    h, w = x.shape[-2:]
    oh, ow = int(size[0]), int(size[1])
    if (h, w) == (oh, ow):
        return x
    if torch.onnx.is_in_onnx_export():
        return _OnnxTFResize.apply(x, oh, ow)
    return _tf_resize_gather(x, oh, ow)


def _tf_resize_gather(x: torch.Tensor, oh: int, ow: int) -> torch.Tensor:
    h, w = x.shape[-2:]
    if h == 1 and w == 1:
        return x.expand(*x.shape[:-2], oh, ow)

    def axis(n_in: int, n_out: int):
        src = torch.arange(n_out, dtype=torch.float32, device=x.device) * (n_in / n_out)
        i0 = src.floor().clamp_(0, n_in - 1)
        frac = (src - i0).to(x.dtype)
        i0 = i0.long()
        i1 = (i0 + 1).clamp_(max=n_in - 1)
        return i0, i1, frac

    y0, y1, fy = axis(h, oh)
    x0, x1, fx = axis(w, ow)
    top = x[..., y0, :]
    bot = x[..., y1, :]
    rows = top + (bot - top) * fy.view(-1, 1)
    left = rows[..., x0]
    right = rows[..., x1]
    return left + (right - left) * fx


class static_input_sizes:
    """Context manager for exporting `net` at one input size: a dry run records every
    convolution's input size, so the export sees constant TF 'SAME' paddings."""

    def __init__(self, net: nn.Module, example: torch.Tensor):
        self.net, self.example = net, example

    def __enter__(self):
        convs = [m for m in self.net.modules() if isinstance(m, Conv)]
        hooks = [m.register_forward_pre_hook(lambda m, a: setattr(m, "export_hw", tuple(int(v) for v in a[0].shape[-2:])))
                 for m in convs]
        try:
            with torch.no_grad():
                self.net(self.example)
        finally:
            for h in hooks:
                h.remove()
        self.convs = convs
        return self.net

    def __exit__(self, *exc):
        for m in self.convs:
            m.export_hw = None
        return False

