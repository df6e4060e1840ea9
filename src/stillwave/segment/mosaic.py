"""MOSAIC (Wang and Howard 2021, arXiv 2112.11623), the MLPerf Mobile segmenter, release R4.

The layout is the one of the public TFLite graph ``mobile_segmenter_r4_quant_argmax_uint8``
(MLCommons mobile_open, ADE20K top-31 + background = 32 classes), read op by op: a
MobileNet-style encoder of 16 inverted-residual blocks, all ReLU, output stride 16 (the last
blocks dilated), a "multi-kernel" spatial pyramid pooling (average pools of 8, 4 and 2 cells of
the stride-16 map; each pooled map split in two halves of channels, one half through a 3x3 and
the other through a 5x5 depthwise-separable convolution; the three, resized back, concatenated
with the map and projected) and a two-skip decoder (stride 8: the depthwise output of block 5;
stride 4: the depthwise output of block 1) whose sum is the class logits at stride 4.
TF "SAME" padding and TF's legacy bilinear resize are the ones of stillwave.segment.net.

Input: (B, 3, H, W) float RGB scaled as (pixel - 128) / 127.5 (the graph's input quantisation);
H and W multiples of 128 keep the pools exact (the pipeline's patches are 512). Plain
nn.Modules, no I/O: the importer of the TFLite file is stillwave_train.segment.mosaic_import.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .net import NUM_CLASSES, WATER_CLASSES, Conv, tf_resize_bilinear

__all__ = ["MosaicR4", "MosaicWaterNet", "MOSAIC_BLOCKS", "MOSAIC_INPUT_SCALE", "conv_layers"]

#: (input, expanded, output channels, depthwise kernel, stride, dilation) of blocks 0..15.
MOSAIC_BLOCKS = (
    (32, 96, 32, 3, 2, 1),
    (32, 64, 32, 3, 1, 1),
    (32, 160, 64, 5, 2, 1),
    (64, 192, 64, 3, 1, 1),
    (64, 128, 64, 3, 1, 1),
    (64, 192, 64, 3, 1, 1),
    (64, 384, 128, 5, 2, 1),
    (128, 384, 128, 3, 1, 1),
    (128, 384, 128, 3, 1, 1),
    (128, 384, 128, 3, 1, 1),
    (128, 768, 160, 3, 1, 1),
    (160, 640, 160, 3, 1, 1),
    (160, 960, 192, 3, 1, 1),
    (192, 384, 96, 5, 1, 2),
    (96, 384, 96, 5, 1, 2),
    (96, 384, 96, 5, 1, 2),
)
#: Blocks whose depthwise outputs feed the decoder: stride 4 (64 ch) and stride 8 (192 ch).
_SKIP4, _SKIP8 = 1, 5
#: Average-pool sizes of the pyramid, in cells of the stride-16 map, in the graph's order.
_POOLS = (8, 4, 2)
#: The graph's input quantisation: real = (pixel - 128) * MOSAIC_INPUT_SCALE.
MOSAIC_INPUT_SCALE = 1.0 / 127.5


def _avg_pool_same(x: torch.Tensor, k: int) -> torch.Tensor:
    """TF AVERAGE_POOL_2D, filter = stride = k, 'SAME' (padding left out of the mean)."""
    h, w = x.shape[-2:]
    if h % k == 0 and w % k == 0:
        return F.avg_pool2d(x, k, k)
    ph, pw = (-h) % k, (-w) % k
    pad = (pw // 2, pw - pw // 2, ph // 2, ph - ph // 2)
    s = F.avg_pool2d(F.pad(x, pad), k, k)
    n = F.avg_pool2d(F.pad(torch.ones_like(x[:, :1]), pad), k, k)
    return s / n


class _Block(nn.Module):
    def __init__(self, cin: int, mid: int, cout: int, k: int, stride: int, dilation: int):
        super().__init__()
        self.expand = Conv(cin, mid, 1, act="relu")
        self.dw = Conv(mid, mid, k, stride=stride, dilation=dilation, groups=mid, act="relu")
        self.project = Conv(mid, cout, 1)
        self.residual = stride == 1 and cin == cout

    def forward(self, x: torch.Tensor):  # noqa: D102
        d = self.dw(self.expand(x))
        y = self.project(d)
        return (y + x if self.residual else y), d


class _PoolBranch(nn.Module):
    """One pyramid level: pool, split the channels in halves, 3x3 / 5x5 separable, concat."""

    def __init__(self, cin: int = 448, cout: int = 64):
        super().__init__()
        half = cin // 2
        self.dw3 = Conv(half, half, 3, groups=half, act="relu")
        self.pw3 = Conv(half, cout, 1, act="relu")
        self.dw5 = Conv(half, half, 5, groups=half, act="relu")
        self.pw5 = Conv(half, cout, 1, act="relu")

    def forward(self, x: torch.Tensor, k: int) -> torch.Tensor:  # noqa: D102
        p = _avg_pool_same(x, k)
        a, b = torch.chunk(p, 2, dim=1)
        y = torch.cat([self.pw3(self.dw3(a)), self.pw5(self.dw5(b))], dim=1)
        return tf_resize_bilinear(y, x.shape[-2:])


class MosaicR4(nn.Module):
    """The 32-class network. Output: class logits (B, 32, H/4, W/4) at stride 4."""

    def __init__(self, num_classes: int = NUM_CLASSES):
        super().__init__()
        self.stem = Conv(3, 32, 3, stride=2, act="relu")
        self.blocks = nn.ModuleList(_Block(*b) for b in MOSAIC_BLOCKS)
        self.head = Conv(96, 448, 1, act="relu")
        self.pools = nn.ModuleList(_PoolBranch() for _ in _POOLS)
        self.spp_project = Conv(3 * 128 + 448, 128, 1, act="relu")
        self.skip4_proj = Conv(64, num_classes, 1, act="relu")
        self.dec_conv = Conv(128 + 192, 64, 1, act="relu")
        self.dec_dw = Conv(64, 64, 3, groups=64, act="relu")
        self.dec_pw = Conv(64, num_classes, 1, act="relu")

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        x = self.stem(x)
        skip4 = skip8 = None
        for i, b in enumerate(self.blocks):
            x, d = b(x)
            if i == _SKIP4:
                skip4 = d
            elif i == _SKIP8:
                skip8 = d
        x = self.head(x)
        x = self.spp_project(torch.cat([br(x, k) for br, k in zip(self.pools, _POOLS)] + [x], dim=1))
        y = torch.cat([tf_resize_bilinear(x, skip8.shape[-2:]), skip8], dim=1)
        y = self.dec_pw(self.dec_dw(self.dec_conv(y)))
        return self.skip4_proj(skip4) + tf_resize_bilinear(y, skip4.shape[-2:])

    @staticmethod
    def upsample(logits: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        return tf_resize_bilinear(logits, size)


def conv_layers(net: MosaicR4) -> list[tuple[str, Conv]]:
    """The network's convolutions in the TFLite graph's operator order (the importer maps
    the graph's CONV_2D / DEPTHWISE_CONV_2D ops onto them one by one)."""
    out = [("stem", net.stem)]
    for i, b in enumerate(net.blocks):
        out += [(f"blocks.{i}.expand", b.expand), (f"blocks.{i}.dw", b.dw), (f"blocks.{i}.project", b.project)]
    out += [("head", net.head), ("skip4_proj", net.skip4_proj)]
    for j, br in enumerate(net.pools):
        out += [(f"pools.{j}.dw3", br.dw3), (f"pools.{j}.pw3", br.pw3), (f"pools.{j}.dw5", br.dw5), (f"pools.{j}.pw5", br.pw5)]
    out += [("spp_project", net.spp_project), ("dec_conv", net.dec_conv), ("dec_dw", net.dec_dw), ("dec_pw", net.dec_pw)]
    return out


class MosaicWaterNet(nn.Module):
    """The water head on MOSAIC: the water logit is the log-odds
    of the water classes (22 water, 27 sea) under the 32-way softmax. The input is the
    pipeline's, (pixel - 128) / 128, rescaled here to the graph's (pixel - 128) / 127.5.
    Output: (B, 1, H/4, W/4) logits."""

    input_scale = 128.0 * MOSAIC_INPUT_SCALE

    def __init__(self, water_classes: tuple[int, ...] = WATER_CLASSES):
        super().__init__()
        self.mosaic = MosaicR4()
        mask = torch.zeros(NUM_CLASSES, dtype=torch.bool)
        mask[list(water_classes)] = True
        self.register_buffer("water_mask", mask, persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        logits = self.mosaic(x * self.input_scale)
        # Without boolean indexing (ONNX): the excluded classes get -1e4, exp() makes them 0.
        bw = torch.where(self.water_mask, 0.0, -1e4).view(1, -1, 1, 1)
        bo = torch.where(self.water_mask, -1e4, 0.0).view(1, -1, 1, 1)
        return (logits + bw).logsumexp(1, keepdim=True) - (logits + bo).logsumexp(1, keepdim=True)

    def probability(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) normalised input -> (B, H, W) water probability at the input size."""
        return torch.sigmoid(tf_resize_bilinear(self(x), x.shape[-2:]))[:, 0]
